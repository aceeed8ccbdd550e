#pragma once
// Helpers for tests that run the real statlin binary (STATLIN_BINARY): a fresh
// temporary directory per test, shell quoting, and capture of the exit code,
// stdout and stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace statlin::testing {

namespace fs = std::filesystem;

// A fresh directory under the system temporary folder, removed on destruction.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "statlin-test-XXXXXX").string();
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = buf.data();
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream s(text);
  std::string line;
  while (std::getline(s, line)) lines.push_back(line);
  return lines;
}

struct RunResult {
  int code = -1;
  std::string out, err;
};

// Runs `statlin args...` with stdout and stderr captured to files in `scratch`.
inline RunResult run_statlin(const std::vector<std::string>& args, const TempDir& scratch) {
  static int counter = 0;
  const std::string tag = std::to_string(++counter);
  const std::string out_file = scratch / ("stdout-" + tag + ".txt");
  const std::string err_file = scratch / ("stderr-" + tag + ".txt");
  std::string cmd = shell_quote(STATLIN_BINARY);
  for (const auto& a : args) cmd += " " + shell_quote(a);
  cmd += " >" + shell_quote(out_file) + " 2>" + shell_quote(err_file) + " </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.code =
      WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  r.out = read_text(out_file);
  r.err = read_text(err_file);
  std::error_code ec;
  fs::remove(out_file, ec);
  fs::remove(err_file, ec);
  return r;
}

// Files left behind by an interrupted atomic write (`NAME.tmp` or `NAME.tmp.<pid>`).
inline std::vector<std::string> temporary_files_in(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return found;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    const bool ends_tmp = name.size() >= 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;
    if (ends_tmp || name.find(".tmp.") != std::string::npos) found.push_back(e.path().string());
  }
  return found;
}

// The reference open-loop control of scripts/reference_control.py (powered descent, tf = 35 s).
inline std::string write_reference_control(const TempDir& dir) {
  const std::string path = dir / "reference_control.csv";
  const std::string cmd =
      "/usr/bin/python3 " +
      shell_quote(std::string(STATLIN_SOURCE_DIR) + "/scripts/reference_control.py") + " " +
      shell_quote(path) + " 2>/dev/null";
  const int status = std::system(cmd.c_str());
  if (status != 0 || !fs::exists(path))
    ADD_FAILURE() << "scripts/reference_control.py failed (needs /usr/bin/python3 with numpy)";
  return path;
}

// Splits a CSV line at commas.
inline std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) cells.push_back(cell);
  return cells;
}

}  // namespace statlin::testing
