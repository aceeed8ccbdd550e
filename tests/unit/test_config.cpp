// Config: merging of TOML files and --set overrides into a problem's defaults,
// typed lookups, the covariance reader of model/config_matrices, and to_json.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "config/config.hpp"
#include "core/errors.hpp"
#include "model/config_matrices.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"
#include "support/input_error.hpp"

namespace statlin::testing {
namespace {

using statlin::Config;
using statlin::InputError;

// A small default config with one key of every kind.
const char* kDefaults = R"(problem = "demo"
T = 1e6                      # float
nodes = 150                  # integer
flag = true
dispersion = "column"
r0 = [1000.0, 4000.0]
P0 = [1.0, 2.0]
P4 = [1.0, 0.0, 0.0, 1.0]
empty = []
)";

Config defaults() {
  return Config::from_toml(kDefaults, "defaults");
}

TEST(Config, MergeRejectsUnknownKeyNamingKeyAndSource) {
  Config c = defaults();
  expect_input_error([&] { c.merge_toml("foo = 1\n", "user.toml"); }, {"'foo'", "user.toml"});
  expect_input_error([&] { c.merge_toml("[section]\nT = 1\n", "user.toml"); }, {"'section'"});
}

TEST(Config, MergeRejectsTypeChangesNamingKey) {
  Config c = defaults();
  expect_input_error([&] { c.merge_toml("T = \"big\"\n", "u.toml"); }, {"'T'", "number"});
  expect_input_error([&] { c.merge_toml("r0 = 5.0\n", "u.toml"); }, {"'r0'", "array"});
  expect_input_error([&] { c.merge_toml("dispersion = 3\n", "u.toml"); },
                     {"'dispersion'", "string"});
  expect_input_error([&] { c.merge_toml("flag = 1\n", "u.toml"); }, {"'flag'"});
  expect_input_error([&] { c.merge_toml("r0 = [\"a\", \"b\"]\n", "u.toml"); }, {"'r0'"});
  expect_input_error([&] { c.merge_toml("r0 = [[1.0], [2.0]]\n", "u.toml"); }, {"'r0'"});
  expect_input_error([&] { c.merge_toml("T = [1.0]\n", "u.toml"); }, {"'T'"});
}

TEST(Config, BadFileChangesNothing) {
  Config c = defaults();
  // The valid first key must not be applied when a later key is rejected.
  EXPECT_THROW(c.merge_toml("T = 5.0\nfoo = 1\n", "u.toml"), InputError);
  EXPECT_EQ(c.number("T"), 1e6);
  EXPECT_THROW(c.merge_toml("T = 5.0\nr0 = \"x\"\n", "u.toml"), InputError);
  EXPECT_EQ(c.number("T"), 1e6);
}

TEST(Config, MalformedTomlIsInputErrorNamingSource) {
  Config c = defaults();
  expect_input_error([&] { c.merge_toml("T = [1.0\n", "broken.toml"); }, {"broken.toml"});
  expect_input_error([&] { (void)Config::from_toml("= 3\n", "dflt.toml"); }, {"dflt.toml"});
}

TEST(Config, IntegersAcceptedForFloats) {
  Config c = defaults();
  c.merge_toml("T = 2000000\nr0 = [1, -2]\n", "u.toml");
  EXPECT_EQ(c.number("T"), 2e6);
  EXPECT_EQ(c.vector("r0", 2), (std::vector<double>{1.0, -2.0}));
  // An empty default array accepts numbers.
  c.merge_toml("empty = [1, 2.5]\n", "u.toml");
  EXPECT_EQ(c.vector("empty"), (std::vector<double>{1.0, 2.5}));
}

TEST(Config, TypedLookupsNameTheKey) {
  const Config c = defaults();
  EXPECT_EQ(c.integer("nodes"), 150);
  EXPECT_EQ(c.number("nodes"), 150.0);  // an integer is a number
  EXPECT_TRUE(c.boolean("flag"));
  EXPECT_EQ(c.string("dispersion"), "column");
  expect_input_error([&] { (void)c.number("dispersion"); }, {"'dispersion'"});
  expect_input_error([&] { (void)c.integer("T"); }, {"'T'"});
  expect_input_error([&] { (void)c.string("T"); }, {"'T'"});
  expect_input_error([&] { (void)c.boolean("T"); }, {"'T'"});
  expect_input_error([&] { (void)c.vector("T"); }, {"'T'"});
  expect_input_error([&] { (void)c.number("missing"); }, {"'missing'"});
  EXPECT_TRUE(c.has("T"));
  EXPECT_FALSE(c.has("missing"));
}

TEST(Config, VectorSizeErrors) {
  const Config c = defaults();
  EXPECT_EQ(c.vector("r0").size(), 2u);
  EXPECT_EQ(c.vector("r0", 2), (std::vector<double>{1000.0, 4000.0}));
  expect_input_error([&] { (void)c.vector("r0", 3); }, {"'r0'", "3", "2"});
  expect_input_error([&] { (void)c.vector("r0", 0); }, {"'r0'"});
}

TEST(Config, ApplyOverrideValues) {
  Config c = defaults();
  c.apply_override("r0=[1.5, -2]");
  EXPECT_EQ(c.vector("r0", 2), (std::vector<double>{1.5, -2.0}));
  c.apply_override("T=2.5e6");
  EXPECT_EQ(c.number("T"), 2.5e6);
  c.apply_override("T=-3");
  EXPECT_EQ(c.number("T"), -3.0);
  // A bare word is a string; a quoted string is the same string.
  c.apply_override("dispersion=diagonal");
  EXPECT_EQ(c.string("dispersion"), "diagonal");
  c.apply_override("dispersion=\"column\"");
  EXPECT_EQ(c.string("dispersion"), "column");
  c.apply_override("dispersion='quoted words'");
  EXPECT_EQ(c.string("dispersion"), "quoted words");
  // A value containing '=' is kept whole.
  c.apply_override("dispersion=a=b");
  EXPECT_EQ(c.string("dispersion"), "a=b");
  c.apply_override("flag=false");
  EXPECT_FALSE(c.boolean("flag"));
  c.apply_override("nodes=40");
  EXPECT_EQ(c.integer("nodes"), 40);
}

TEST(Config, ApplyOverrideErrors) {
  Config c = defaults();
  expect_input_error([&] { c.apply_override("foo=1"); }, {"'foo'"});
  expect_input_error([&] { c.apply_override("T"); }, {"T", "key=value"});
  expect_input_error([&] { c.apply_override("=5"); }, {"key=value"});
  // A bare word for a number is a string, so a type error naming the key.
  expect_input_error([&] { c.apply_override("T=abc"); }, {"'T'"});
  expect_input_error([&] { c.apply_override("r0=[1,2"); }, {"'r0'"});
  expect_input_error([&] { c.apply_override("flag=yes"); }, {"'flag'"});
  EXPECT_EQ(c.number("T"), 1e6);
  EXPECT_EQ(c.vector("r0"), (std::vector<double>{1000.0, 4000.0}));
}

TEST(Config, ProblemCannotChange) {
  Config c = defaults();
  expect_input_error([&] { c.apply_override("problem=other"); }, {"'problem'"});
  expect_input_error([&] { c.merge_toml("problem = \"other\"\n", "u.toml"); }, {"'problem'"});
  expect_input_error([&] { c.apply_override("problem=5"); }, {"'problem'"});
  // Restating the same problem is fine.
  c.merge_toml("problem = \"demo\"\n", "u.toml");
  c.apply_override("problem=demo");
  EXPECT_EQ(c.string("problem"), "demo");
}

TEST(Config, MergeFile) {
  statlin::testing::TempDir dir;
  const std::string path = dir / "user.toml";
  statlin::testing::write_text(path, "T = 42.0\ndispersion = \"diagonal\"\n");
  Config c = defaults();
  c.merge_file(path);
  EXPECT_EQ(c.number("T"), 42.0);
  EXPECT_EQ(c.string("dispersion"), "diagonal");
  expect_input_error([&] { c.merge_file(dir / "missing.toml"); }, {"missing.toml"});
  statlin::testing::write_text(path, "foo = 1\n");
  expect_input_error([&] { c.merge_file(path); }, {"user.toml", "'foo'"});
}

// ---- covariance_from_config ---------------------------------------------------

Config with_p(const std::string& p) {
  Config c = defaults();
  c.apply_override("P0=" + p);
  return c;
}

TEST(ConfigMatrices, CovarianceDiagonalForm) {
  const Eigen::MatrixXd P = statlin::covariance_from_config(with_p("[4, 9]"), "P0", 2);
  Eigen::Matrix2d want;
  want << 4, 0, 0, 9;
  EXPECT_EQ(P, want);
  // Zero variances are allowed (semi-definite).
  EXPECT_EQ(statlin::covariance_from_config(with_p("[0, 0]"), "P0", 2),
            Eigen::MatrixXd::Zero(2, 2));
}

TEST(ConfigMatrices, CovarianceFullFormIsRowMajor) {
  const Eigen::MatrixXd P =
      statlin::covariance_from_config(with_p("[4, 1.5, 0.5,  1.5, 9, -1,  0.5, -1, 2]"), "P0", 3);
  Eigen::Matrix3d want;
  want << 4, 1.5, 0.5, 1.5, 9, -1, 0.5, -1, 2;
  EXPECT_EQ(P, want);
  // Singular but semi-definite.
  const Eigen::MatrixXd S = statlin::covariance_from_config(with_p("[1, 1, 1, 1]"), "P0", 2);
  EXPECT_EQ(S, Eigen::MatrixXd::Ones(2, 2));
}

TEST(ConfigMatrices, CovarianceChecks) {
  using statlin::covariance_from_config;
  expect_input_error([&] { covariance_from_config(with_p("[1, 2, 3]"), "P0", 2); },
                     {"'P0'", "2", "4", "3"});
  expect_input_error([&] { covariance_from_config(with_p("[1, 0.5, 0.4, 1]"), "P0", 2); },
                     {"'P0'", "symmetric"});
  expect_input_error([&] { covariance_from_config(with_p("[1, -1]"), "P0", 2); },
                     {"'P0'", "semi-definite"});
  expect_input_error([&] { covariance_from_config(with_p("[1, 2, 2, 1]"), "P0", 2); },
                     {"'P0'", "semi-definite"});
  expect_input_error([&] { covariance_from_config(with_p("[nan, 1]"), "P0", 2); }, {"'P0'"});
  expect_input_error([&] { covariance_from_config(with_p("[inf, 1]"), "P0", 2); }, {"'P0'"});
  // Non-finite off-diagonal entries slip past a symmetry test written as
  // |P - P^T| > tol (inf - inf is nan) and past the eigenvalue test (nan < x is false).
  expect_input_error([&] { covariance_from_config(with_p("[1, inf, inf, 1]"), "P0", 2); },
                     {"'P0'"});
  expect_input_error([&] { covariance_from_config(with_p("[1, nan, nan, 1]"), "P0", 2); },
                     {"'P0'"});
  expect_input_error([&] { covariance_from_config(with_p("\"x\""), "P0", 2); }, {"'P0'"});
}

TEST(ConfigMatrices, OtherReaders) {
  Config c = defaults();
  EXPECT_EQ(statlin::vector_from_config(c, "r0", 2), Eigen::Vector2d(1000.0, 4000.0));
  expect_input_error([&] { statlin::vector_from_config(c, "r0", 3); }, {"'r0'"});
  EXPECT_EQ(statlin::diagonal_weight_from_config(c, "P0", 2, 2.0),
            Eigen::Vector2d(2.0, 4.0).asDiagonal().toDenseMatrix());
  c.apply_override("P0=[1, -1]");
  expect_input_error([&] { statlin::diagonal_weight_from_config(c, "P0", 2); }, {"'P0'"});
  EXPECT_EQ(statlin::positive_from_config(c, "T"), 1e6);
  c.apply_override("T=0");
  expect_input_error([&] { statlin::positive_from_config(c, "T"); }, {"'T'", "positive"});
  EXPECT_EQ(statlin::positive_from_config(c, "T", true), 0.0);
  c.apply_override("T=-1");
  expect_input_error([&] { statlin::positive_from_config(c, "T", true); }, {"'T'"});
  c.apply_override("T=inf");
  expect_input_error([&] { statlin::positive_from_config(c, "T"); }, {"'T'"});
}

// ---- to_json / to_toml --------------------------------------------------------

TEST(Config, ToJsonRoundTrip) {
  Config c = defaults();
  c.apply_override("T=0.30000000000000004");
  c.apply_override("r0=[1e-300, -2.5, 123456789.123456789]");
  c.apply_override("dispersion=\"a \\\"quoted\\\" word\"");
  const nlohmann::json j = c.to_json();
  EXPECT_EQ(j.at("problem"), "demo");
  EXPECT_EQ(j.at("T").get<double>(), 0.1 + 0.2);
  EXPECT_TRUE(j.at("nodes").is_number_integer());
  EXPECT_EQ(j.at("nodes").get<long>(), 150);
  EXPECT_EQ(j.at("flag"), true);
  EXPECT_EQ(j.at("dispersion"), "a \"quoted\" word");
  EXPECT_EQ(j.at("r0").get<std::vector<double>>(),
            (std::vector<double>{1e-300, -2.5, 123456789.123456789}));
  EXPECT_EQ(j.at("P4").get<std::vector<double>>(), (std::vector<double>{1, 0, 0, 1}));
  EXPECT_TRUE(j.at("empty").is_array());
  EXPECT_EQ(j.size(), c.keys().size());
  // Through the JSON text and back: the same values.
  const nlohmann::json back = nlohmann::json::parse(j.dump());
  EXPECT_EQ(back, j);
  // And through TOML text: from_toml(to_toml()) has the same JSON.
  const Config again = Config::from_toml(c.to_toml(), "round trip");
  EXPECT_EQ(again.to_json(), j) << c.to_toml();
}

TEST(Config, EffectiveValuesOfALoadedProblem) {
  // Overrides apply in order; the last one wins; the file is merged before them.
  statlin::testing::TempDir dir;
  const std::string file = dir / "descent.toml";
  statlin::testing::write_text(
      file, "problem = \"powered_descent_open_loop\"\nmu0 = 30000\numax = 0.7\n");
  const auto p = statlin::load_problem(file, {"umax=0.75", "mu0=35000.5", "umax=0.6"});
  EXPECT_EQ(p.config.number("mu0"), 35000.5);
  EXPECT_EQ(p.config.number("umax"), 0.6);
  EXPECT_EQ(p.ocp->data().m0(4), 35000.5);
  const nlohmann::json j = p.config.to_json();
  EXPECT_EQ(j.at("umax").get<double>(), 0.6);
  EXPECT_EQ(j.at("T").get<double>(), 1e6);
  // Every default key is present in the effective config.
  const auto entry = statlin::find_problem("powered_descent_open_loop");
  const Config d = Config::from_toml(entry.default_config, "defaults");
  EXPECT_EQ(p.config.keys(), d.keys());
}

TEST(Config, EveryBuiltInDefaultConfigParses) {
  for (const auto& e : statlin::problem_registry()) {
    const Config c = Config::from_toml(e.default_config, e.name);
    EXPECT_EQ(c.string("problem"), e.name);
    // Continuable keys are scalar numbers of the config.
    for (const auto& k : e.continuable) {
      ASSERT_TRUE(c.has(k)) << e.name << ": " << k;
      EXPECT_NO_THROW((void)c.number(k)) << e.name << ": " << k;
    }
  }
}

}  // namespace
}  // namespace statlin::testing
