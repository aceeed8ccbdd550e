// The TOML config and its `--set` overrides, as every command reads them
// (problems/registry.hpp: load_problem_from_toml). Input: the TOML text, then
// optionally a line "%%" and one `--set` assignment a line. Either the
// problem is refused with a one-line InputError, or it is built and its config
// round-trips: written (Config::to_toml), read again, it has the same values
// and writes the same text.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "fuzz_support.hpp"
#include "problems/registry.hpp"

using namespace statlin;

namespace {

void check_round_trip(const Config& config) {
  const std::string text = config.to_toml();
  Config again = Config::from_toml("", "empty");
  try {
    again = Config::from_toml(text, "round trip");
  } catch (const InputError& e) {
    fuzz::finding(std::string("a written config does not read back: ") + e.what() + "\n" + text);
  }
  fuzz::require(again.keys() == config.keys(), "round trip: other keys\n" + text);
  fuzz::require(again.to_json().dump() == config.to_json().dump(),
                "round trip: other values\n" + text);
  fuzz::require(again.to_toml() == text, "round trip: written again, other text\n" + text);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::string toml = input;
  std::vector<std::string> overrides;
  const std::size_t mark = input.find("\n%%\n");
  if (mark != std::string::npos) {
    toml = input.substr(0, mark + 1);
    std::size_t begin = mark + 4;
    while (begin <= input.size()) {
      std::size_t end = input.find('\n', begin);
      if (end == std::string::npos) end = input.size();
      if (end > begin) overrides.push_back(input.substr(begin, end - begin));
      begin = end + 1;
    }
  }
  fuzz::expect_read_or_refusal([&] {
    const ProblemInstance problem = load_problem_from_toml(toml, "fuzz.toml", overrides);
    fuzz::require(problem.ocp != nullptr, "a problem without an OCP");
    check_round_trip(problem.config);
  });
  return 0;
}
