#pragma once
// What every harness checks besides "no crash": a reader either returns or
// throws InputError with a one-line message; any other exception, an empty or
// multi-line message, or a broken invariant aborts (a finding, for libFuzzer
// and for the replay tests alike).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.hpp"

namespace statlin::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::abort();
}

inline void require(bool ok, const std::string& what) {
  if (!ok) finding(what);
}

// A refusal as the program prints it: non-empty and on one line.
inline void check_refusal(const InputError& e) {
  const std::string m = e.what();
  require(!m.empty(), "InputError with an empty message");
  require(m.find('\n') == std::string::npos && m.find('\r') == std::string::npos,
          "InputError message on more than one line: " + m);
}

// Runs `read`; InputError is a refusal (checked), anything else a finding.
template <class F>
void expect_read_or_refusal(F&& read) {
  try {
    read();
  } catch (const InputError& e) {
    check_refusal(e);
  } catch (const std::exception& e) {
    finding(std::string("not an InputError: ") + e.what());
  }
}

// A folder of this process for the inputs of readers that take a path
// (under TMPDIR, else /tmp; removed when the process ends normally).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(base != nullptr ? base : "/tmp") /
                              ("statlin-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch_dir(), ec);
    });
    return d;
  }();
  return dir;
}

inline std::string write_scratch(const std::string& name, const std::uint8_t* data,
                                 std::size_t size) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p.string();
}

}  // namespace statlin::fuzz
