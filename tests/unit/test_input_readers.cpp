// The classes of bad input the fuzz harnesses (tests/fuzz/) found in the
// readers of outside input, one test each: every one is refused with a
// one-line InputError naming the file or key, and what is accepted writes
// back to the same values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "config/config.hpp"
#include "core/errors.hpp"
#include "io/csv.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "studies/continue_path.hpp"
#include "studies/solution_files.hpp"
#include "support/cli_run.hpp"
#include "support/input_error.hpp"

namespace statlin::testing {
namespace {

// A small valid solution.json of the double integrator (3 nodes).
nlohmann::json small_solution() {
  return {{"problem", "double_integrator"},
          {"config_toml", "problem = \"double_integrator\"\nnodes = 3\n"},
          {"tf", 1.0},
          {"t", {0.0, 0.5, 1.0}},
          {"u", {{1.0}, {0.0}, {-1.0}}},
          {"z", {{0.0, 0.0}, {0.25, 0.5}, {1.0, 0.0}}},
          {"costate0", {1.0, 2.0}},
          {"costate", {{1.0, 2.0}, {1.0, 1.5}, {1.0, 1.0}}}};
}

std::string written(const TempDir& dir, const nlohmann::json& j, const char* name) {
  const std::string path = dir / name;
  write_text(path, j.dump());
  return path;
}

TEST(InputReaders, ASmallSolutionIsRead) {
  TempDir dir;
  const StoredSolution s = read_solution(written(dir, small_solution(), "ok.json"));
  EXPECT_EQ(s.guess.z.rows(), 2);
  EXPECT_EQ(s.guess.z.cols(), 3);
  EXPECT_EQ(s.costate.cols(), 3);
}

TEST(InputReaders, SolutionWithRaggedRowsIsRefused) {
  // A node with more states (or controls) than the first wrote past the
  // matrices sized by the first node.
  TempDir dir;
  nlohmann::json j = small_solution();
  j["z"][2] = {1.0, 0.0, 7.0, 8.0};
  expect_input_error([&] { read_solution(written(dir, j, "z.json")); }, {"z.json", "'z'"});
  j = small_solution();
  j["u"][1] = {1.0, 2.0};
  expect_input_error([&] { read_solution(written(dir, j, "u.json")); }, {"u.json", "'u'"});
  j = small_solution();
  j["u"] = {nlohmann::json::array(), nlohmann::json::array(), nlohmann::json::array()};
  expect_input_error([&] { read_solution(written(dir, j, "empty.json")); }, {"empty.json", "'u'"});
}

TEST(InputReaders, SolutionWithTimesThatDoNotIncreaseIsRefused) {
  TempDir dir;
  nlohmann::json j = small_solution();
  j["t"] = {0.0, -0.5, 1.0};
  expect_input_error([&] { read_solution(written(dir, j, "t.json")); }, {"t.json", "increasing"});
  j["t"] = {0.0, 1.0, 1.0};
  expect_input_error([&] { read_solution(written(dir, j, "t2.json")); }, {"t2.json", "increasing"});
}

TEST(InputReaders, SolutionWithNumbersBeyondDoubleIsRefused) {
  // JSON has no inf; nlohmann refuses 1e999 (and the reader would refuse a
  // non-finite value).
  TempDir dir;
  const std::string base = small_solution().dump();
  const auto with = [&](const std::string& from, const std::string& to, const char* name) {
    std::string text = base;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const std::string path = dir / name;
    write_text(path, text);
    return path;
  };
  expect_input_error([&] { read_solution(with("\"tf\":1.0", "\"tf\":1e999", "tf.json")); },
                     {"tf.json"});
  expect_input_error([&] { read_solution(with("[0.25,0.5]", "[0.25,1e999]", "z.json")); },
                     {"z.json"});
  expect_input_error([&] { read_solution(with("[1.0,1.5]", "[1.0,-1e999]", "l.json")); },
                     {"l.json"});
}

TEST(InputReaders, SolutionWithAMalformedIndirectBlockIsRefused) {
  TempDir dir;
  nlohmann::json j = small_solution();
  j["indirect"] = {{"arcs", "one"}, {"unknown_values", {1.0}}};
  const std::string path = written(dir, j, "ind.json");
  const StoredSolution s = read_solution(path);
  expect_input_error([&] { indirect_guess(s, s.guess.u, path, 1); }, {"ind.json", "indirect"});
  j["indirect"] = {{"arcs", 1}, {"unknown_values", "x"}};
  const std::string path2 = written(dir, j, "ind2.json");
  expect_input_error([&] { indirect_guess(s, s.guess.u, path2, 1); }, {"ind2.json", "indirect"});
  j["indirect"] = 5;  // not an object: no unknowns, not an error
  const std::string path3 = written(dir, j, "ind3.json");
  EXPECT_EQ(indirect_guess(s, s.guess.u, path3, 1).unknowns.size(), 0);
}

// continuation.json with `arguments` = the stored arguments of a path and `change`.
std::string continuation_dir(const TempDir& dir, const std::string& name,
                             const nlohmann::json& change) {
  ContinuePathOptions o;
  o.config = "double_integrator";
  o.param = "time_weight";
  o.from = 0;
  o.to = 1;
  nlohmann::json args = arguments_json(o);
  for (const auto& [k, v] : change.items()) args[k] = v;
  const std::string d = dir / name;
  std::filesystem::create_directories(d);
  write_text(d + "/continuation.json", nlohmann::json{{"arguments", args}}.dump());
  return d;
}

TEST(InputReaders, ContinuationArgumentsOfTheWrongKindOrRangeAreRefused) {
  // A float for an int field was cast (undefined out of range); an integer
  // out of the field's range wrapped.
  TempDir dir;
  const auto refused = [&](const char* name, const nlohmann::json& change, const char* key) {
    const std::string d = continuation_dir(dir, name, change);
    expect_input_error([&] { stored_arguments(d, {}); }, {"continuation.json", key});
  };
  refused("a", {{"max_steps", 1e300}}, "max_steps");
  refused("b", {{"nodes", 2.5}}, "nodes");
  refused("c", {{"arcs", 4294967297LL}}, "arcs");
  refused("d", {{"threads", -4294967297LL}}, "threads");
  refused("e", {{"mc_seed", std::numeric_limits<std::uint64_t>::max()}}, "mc_seed");
  refused("f", {{"mc_threads", "2"}}, "mc_threads");
  refused("g", {{"from", "0"}}, "from");
  refused("h", {{"config", 3}}, "continuation.json");
  const std::string ok = continuation_dir(dir, "ok", {{"max_steps", 7}, {"mc_seed", 5}});
  const ContinuePathOptions o = stored_arguments(ok, {});
  EXPECT_EQ(o.max_steps, 7);
  EXPECT_EQ(o.mc_seed, 5);
}

TEST(InputReaders, ContinuationArgumentsWithANonFiniteNumberAreRefused) {
  TempDir dir;
  const std::string d = continuation_dir(dir, "p", nlohmann::json::object());
  std::string text = "{\"arguments\": {\"from\": 1e999}}";
  write_text(d + "/continuation.json", text);
  expect_input_error([&] { stored_arguments(d, {}); }, {"continuation.json", "1e999"});
}

TEST(InputReaders, ConfigMessagesStayOnOneLine) {
  // A quoted TOML key holds any character; the message shows it escaped.
  expect_input_error(
      [] { load_problem_from_toml("problem = \"double_integrator\"\n\"a\\nb\" = 1\n", "k.toml"); },
      {"k.toml", "a\\x0ab"});
  expect_input_error(
      [] { load_problem_from_toml("problem = \"double_integrator\"\nx0 = [\n", "u.toml"); },
      {"u.toml"});
}

TEST(InputReaders, TomlThatTomlPlusPlusDoesNotSurviveIsRefusedFirst) {
  // A non-ASCII character outside a string (toml++: an unreachable branch),
  // a table header without a key (toml++: an assertion, the program aborted),
  // a '}' where an array expects a value (an assertion too), arrays nested
  // deeper than 32.
  expect_input_error(
      [] {
        load_problem_from_toml("problem = \"double_integrator\"\ntime_weight=\xcd\x96 1\n",
                               "a.toml");
      },
      {"a.toml:2", "non-ASCII"});
  expect_input_error(
      [] { load_problem_from_toml("problem = \"double_integrator\"\n[ = 1\n", "h.toml"); },
      {"h.toml:2", "table header"});
  expect_input_error(
      [] { load_problem_from_toml("problem = \"double_integrator\"\n[[ .x]]\n", "h2.toml"); },
      {"h2.toml:2", "table header"});
  expect_input_error(
      [] { load_problem_from_toml("problem = \"double_integrator\"\nx0 = [1.0, }\n", "b.toml"); },
      {"b.toml:2", "array"});
  const std::string deep = "problem = \"double_integrator\"\nx0 = " + std::string(40, '[') + "1" +
                           std::string(40, ']') + "\n";
  expect_input_error([&] { load_problem_from_toml(deep, "d.toml"); }, {"d.toml:2", "nested"});
  // Still read: non-ASCII in strings and comments, brackets in strings, headers.
  Config c = Config::from_toml(
      "# é σ\ns = \"→ [[[[\"\nt = '''\n]]]] 日'''\nv = [{a = [1]}, {}]\n[tab]\nx = 1\n[[arr]]\ny = "
      "2\n",
      "ok");
  EXPECT_EQ(c.string("s"), "\xe2\x86\x92 [[[[");
  // A --set value that is not TOML is a string, also when it is not ASCII.
  Config d = Config::from_toml("problem = \"demo\"\nname = \"x\"\n", "defaults");
  d.apply_override("name=→");
  EXPECT_EQ(d.string("name"), "\xe2\x86\x92");
  // toml++ 3.3 cannot test U+00A1 to U+0499 (and two more ranges) for
  // whitespace: refused outside comments, in strings too.
  expect_input_error([&] { d.apply_override("name=é"); }, {"--set name", "toml++"});
  expect_input_error([] { Config::from_toml("s = \"é\"\n", "e.toml"); }, {"e.toml:1"});
  expect_input_error([] { Config::from_toml("s = \"\xef\xaf\xab\"\n", "f.toml"); },
                     {"f.toml:1"});  // U+FBEB
  // ... also right after a backslash in a string (U+FE7F)
  expect_input_error([] { Config::from_toml("s = \"\"\"\\\xef\xb9\xbf\"\"\"\n", "g.toml"); },
                     {"g.toml:1"});
}

TEST(InputReaders, CsvMessagesQuotingACellStayOnOneLine) {
  TempDir dir;
  const std::string path = dir / "c.csv";
  write_text(path, "t,u\n0,1\n1,2\r5\n");
  expect_input_error([&] { read_csv(path); }, {"c.csv:3", "2\\x0d5"});
}

TEST(InputReaders, AnEmptyDefaultArrayAcceptsNumbersOnly) {
  Config c = Config::from_toml("problem = \"demo\"\nextra = []\n", "defaults");
  c.merge_toml("extra = [1, 2.5]\n", "u.toml");
  expect_input_error([&] { c.merge_toml("extra = [\"a\"]\n", "u.toml"); }, {"'extra'"});
  expect_input_error([&] { c.merge_toml("extra = [1979-05-27]\n", "u.toml"); }, {"'extra'"});
  expect_input_error([&] { c.merge_toml("extra = [[1.0]]\n", "u.toml"); }, {"'extra'"});
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(InputReaders, ConfigTomlWritesEveryValueExactly) {
  Config c =
      Config::from_toml("problem = \"demo\"\nx = 1.0\nv = [1.0]\nn = 1\ns = \"\"\n", "defaults");
  const double values[] = {0.1,       1e300, 5e-324, -0.0,
                           1.0 / 3.0, 2.0,   -1e-7,  std::numeric_limits<double>::infinity()};
  for (const double v : values) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    std::string literal = std::isinf(v) ? "inf" : buf;
    if (literal.find_first_of(".en") == std::string::npos) literal += ".0";  // a float
    c.apply_override("x=" + literal);
    const Config again = Config::from_toml(c.to_toml(), "round trip");
    EXPECT_TRUE(same_bits(again.number("x"), v)) << c.to_toml();
    EXPECT_THROW((void)again.integer("x"), InputError) << "a float written as an integer";
  }
  c.apply_override("x=nan");
  EXPECT_TRUE(std::isnan(Config::from_toml(c.to_toml(), "rt").number("x")));
  c.apply_override("x=0.25");  // NaN is not equal to itself in the JSON below
  c.apply_override("n=-9223372036854775808");
  c.apply_override("s=\"tab\\t quote\\\" back\\\\ bell\\u0007 \\u00e9\"");
  c.apply_override("v=[1e-300, 2, -0.0]");
  const Config again = Config::from_toml(c.to_toml(), "round trip");
  EXPECT_EQ(again.integer("n"), std::numeric_limits<long>::min());
  EXPECT_EQ(again.string("s"), "tab\t quote\" back\\ bell\a \xc3\xa9");
  EXPECT_EQ(again.to_json(), c.to_json());
  EXPECT_EQ(again.to_toml(), c.to_toml());
}

}  // namespace
}  // namespace statlin::testing
