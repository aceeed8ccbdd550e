// The command-line contract of docs/file-formats.md, through the real binary
// (STATLIN_BINARY): `problems`, `simulate`'s files and headers, and the rules
// for bad input (exit code 2, one line on stderr naming the key or file,
// nothing written) and solver failures (exit code 1).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/config.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

namespace st = statlin::testing;
namespace fs = std::filesystem;

const std::vector<std::string> kDescentStates = {"y", "z", "vy", "vz", "mu"};

// The trajectory.csv header by the rule of docs/file-formats.md.
std::string expected_header(const std::vector<std::string>& states,
                            const std::vector<std::string>& controls) {
  std::string h = "t";
  for (const auto& s : states) h += ",m_" + s;
  for (std::size_t i = 0; i < states.size(); ++i)
    for (std::size_t j = i; j < states.size(); ++j) h += ",P_" + states[i] + "_" + states[j];
  for (const auto& c : controls) h += "," + c;
  return h + ",u_norm";
}

std::vector<double> row_numbers(const std::string& line) {
  std::vector<double> v;
  for (const auto& c : st::split_csv(line)) v.push_back(std::stod(c));
  return v;
}

void expect_no_temporary_files(const fs::path& dir) {
  const auto tmp = st::temporary_files_in(dir);
  EXPECT_TRUE(tmp.empty()) << ::testing::PrintToString(tmp);
}

// ---- problems ---------------------------------------------------------------------

// Every registered problem is listed once, with exactly the keys its default
// TOML tags `# continuable`; and the keys the tests and the paper scripts
// continue in stay continuable.
TEST(Cli, ProblemsListsEveryProblemAndItsContinuableKeys) {
  st::TempDir dir;
  const auto r = st::run_statlin({"problems"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = st::lines_of(r.out);
  // The problem's own line, then its block up to the next problem.
  std::map<std::string, std::string> blocks;
  for (auto it = lines.begin(); it != lines.end(); ++it) {
    if (it->empty() || (*it)[0] == ' ') continue;
    std::string block;
    for (auto b = it + 1; b != lines.end() && !b->empty() && (*b)[0] == ' '; ++b)
      block += *b + "\n";
    EXPECT_TRUE(blocks.emplace(*it, block).second) << *it << " listed twice";
  }
  auto continuable_line = [&](const std::string& name) {
    const std::string& block = blocks.at(name);
    const auto pos = block.find("continuable:");
    return pos == std::string::npos ? std::string()
                                    : block.substr(pos, block.find('\n', pos) - pos);
  };
  const auto registry = statlin::problem_registry();
  EXPECT_EQ(blocks.size(), registry.size()) << r.out;
  for (const auto& e : registry) {
    ASSERT_EQ(blocks.count(e.name), 1u) << e.name << " not listed:\n" << r.out;
    std::string expected = "continuable:";
    for (const auto& k : statlin::tagged_keys(e.default_config, "continuable")) expected += " " + k;
    EXPECT_EQ(continuable_line(e.name), expected) << e.name;
  }
  const std::vector<std::pair<std::string, std::vector<std::string>>> relied_on = {
      {"powered_descent_open_loop", {"eps_b", "sigma_scale", "Q_scale", "P0_scale"}},
      {"powered_descent_saturated", {"eps", "gain_penalty", "sigma_scale", "Q_scale", "P0_scale"}},
      {"powered_descent_chance",
       {"p", "barrier", "gain_penalty", "sigma_scale", "Q_scale", "P0_scale"}},
      {"linear_oscillator", {"sigma_scale", "Q_scale", "control_weight"}},
      {"double_integrator", {"time_weight"}},
  };
  for (const auto& [name, keys] : relied_on) {
    ASSERT_EQ(blocks.count(name), 1u) << name << " not listed:\n" << r.out;
    const std::string line = continuable_line(name) + " ";
    for (const auto& k : keys)
      EXPECT_NE(line.find(" " + k + " "), std::string::npos) << name << ": " << k;
  }
}

TEST(Cli, ProblemsNamePrintsTomlThatParsesBack) {
  st::TempDir dir;
  for (const auto& e : statlin::problem_registry()) {
    const auto r = st::run_statlin({"problems", e.name}, dir);
    ASSERT_EQ(r.code, 0) << e.name << ": " << r.err;
    const statlin::Config printed = statlin::Config::from_toml(r.out, "stdout");
    EXPECT_EQ(printed.string("problem"), e.name);
    EXPECT_EQ(printed.to_json(), statlin::Config::from_toml(e.default_config, "d").to_json())
        << e.name;
    // The printed file is itself a valid CONFIG for load_problem.
    const std::string file = dir / (e.name + ".toml");
    st::write_text(file, r.out);
    EXPECT_NO_THROW(statlin::load_problem(file, {})) << e.name;
  }
  const auto bad = st::run_statlin({"problems", "no_such_problem"}, dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(st::lines_of(bad.err).size(), 1u) << bad.err;
  EXPECT_NE(bad.err.find("no_such_problem"), std::string::npos) << bad.err;
}

// ---- simulate: files and headers ------------------------------------------------

TEST(Cli, SimulateOpenLoopTrajectoryCsv) {
  st::TempDir dir;
  const std::string control = st::write_reference_control(dir);
  const std::string out = dir / "out";
  const auto r = st::run_statlin({"simulate", "powered_descent_open_loop_as_printed", "--control",
                                  control, "--outputs", "51", "--out", out},
                                 dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  // Without --samples: trajectory.csv only.
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(out)) files.push_back(e.path().filename().string());
  EXPECT_EQ(files, std::vector<std::string>{"trajectory.csv"});

  const auto lines = st::lines_of(st::read_text(out + "/trajectory.csv"));
  ASSERT_EQ(lines.size(), 52u);
  const std::string header = expected_header(kDescentStates, {"u_y", "u_z"});
  EXPECT_EQ(header.rfind("t,m_y,m_z,m_vy,m_vz,m_mu,P_y_y,P_y_z,", 0), 0u);
  EXPECT_NE(header.find(",P_vz_mu,P_mu_mu,u_y,u_z,u_norm"), std::string::npos);
  EXPECT_EQ(lines[0], header);
  const std::size_t columns = 1 + 5 + 15 + 2 + 1;
  // Rows: t from 0 to 35 s on the uniform output grid; the initial row is (m0, P0).
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const auto v = row_numbers(lines[k]);
    ASSERT_EQ(v.size(), columns) << k;
    EXPECT_NEAR(v[0], 35.0 * (k - 1) / 50.0, 1e-12);
    EXPECT_NEAR(v.back(), std::hypot(v[21], v[22]), 1e-12);
    EXPECT_GE(v.back(), 0.2);
    EXPECT_LE(v.back(), 0.8);
  }
  const auto first = row_numbers(lines[1]);
  const std::vector<double> m0 = {1000, 4000, -75, -200, 40000};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(first[1 + i], m0[i]);
  EXPECT_EQ(first[6], 100.0);    // P_y_y
  EXPECT_EQ(first[7], 0.0);      // P_y_z
  EXPECT_EQ(first[20], 1600.0);  // P_mu_mu
  const auto ref = st::lines_of(st::read_text(control));
  const auto u0 = row_numbers(ref[1]);
  EXPECT_EQ(first[21], u0[1]);
  EXPECT_EQ(first[22], u0[2]);
  // The reference control lands the mean: r = v = 0 at tf.
  const auto last = row_numbers(lines.back());
  for (int i = 1; i <= 4; ++i) EXPECT_LT(std::abs(last[i]), 1.0) << lines[0];
  expect_no_temporary_files(out);
}

std::string constant_feedback_control(const st::TempDir& dir, const std::vector<double>& nu) {
  std::string text =
      "t,nu_rho,nu_theta,nu_Kn_y,nu_Kn_z,nu_Kn_vy,nu_Kn_vz,nu_Kd_y,nu_Kd_z,nu_Kd_vy,nu_Kd_vz\n";
  for (double t : {0.0, 10.0}) {
    text += std::to_string(t);
    for (double x : nu) {
      char buf[40];
      std::snprintf(buf, sizeof buf, ",%.17g", x);
      text += buf;
    }
    text += "\n";
  }
  const std::string path = dir / "feedback.csv";
  st::write_text(path, text);
  return path;
}

TEST(Cli, SimulateSaturatedFeedbackColumns) {
  st::TempDir dir;
  std::vector<double> nu(10, 0.0);
  nu[0] = 0.5;
  nu[1] = M_PI / 2;
  const std::string control = constant_feedback_control(dir, nu);
  const std::string out = dir / "out";
  const auto r = st::run_statlin(
      {"simulate", "powered_descent_saturated", "--control", control, "--out", out}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = st::lines_of(st::read_text(out + "/trajectory.csv"));
  ASSERT_EQ(lines.size(), 202u);
  const std::vector<std::string> controls = {"nu_rho",   "nu_theta", "nu_Kn_y", "nu_Kn_z",
                                             "nu_Kn_vy", "nu_Kn_vz", "nu_Kd_y", "nu_Kd_z",
                                             "nu_Kd_vy", "nu_Kd_vz"};
  EXPECT_EQ(lines[0], expected_header(kDescentStates, controls));
  // Thrust 0.5 straight up: vy stays -75, the smooth saturation at the middle
  // of [0.2, 0.8] is exactly 0.5, and the mass drops by q 0.5 t.
  const auto last = row_numbers(lines.back());
  ASSERT_EQ(last.size(), 1u + 5 + 15 + 10 + 1);
  EXPECT_DOUBLE_EQ(last[0], 10.0);
  EXPECT_NEAR(last[3], -75.0, 1e-6);
  EXPECT_NEAR(last[5], 40000.0 - 300.0 * 0.5 * 10.0, 1e-3);
  EXPECT_NEAR(last.back(), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(last[21], 0.5);
  EXPECT_DOUBLE_EQ(last[22], M_PI / 2);
  expect_no_temporary_files(out);
}

TEST(Cli, SimulateWithSamplesWritesExactlyTheThreeFiles) {
  st::TempDir dir;
  const std::string control = st::write_reference_control(dir);
  const std::string out = dir / "nested/out";  // parents are created
  const auto r =
      st::run_statlin({"simulate", "powered_descent_open_loop", "--control", control, "--samples",
                       "50", "--steps", "2000", "--outputs", "51", "--out", out},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(out)) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"mc.json", "mc_errors.csv", "trajectory.csv"}));
  const auto j = nlohmann::json::parse(st::read_text(out + "/mc.json"));
  EXPECT_EQ(j.at("samples"), 50);
  EXPECT_EQ(j.at("steps"), 2000);
  EXPECT_EQ(st::lines_of(st::read_text(out + "/mc_errors.csv")).size(), 52u);
  // The effective config is recorded.
  EXPECT_EQ(j.at("config").at("problem"), "powered_descent_open_loop");
  EXPECT_EQ(j.at("config").at("mu0").get<double>(), 40000.0);
  // Running again into the same directory replaces the files, atomically.
  const auto again =
      st::run_statlin({"simulate", "powered_descent_open_loop", "--control", control, "--samples",
                       "50", "--steps", "2000", "--outputs", "51", "--out", out},
                      dir);
  ASSERT_EQ(again.code, 0) << again.err;
  expect_no_temporary_files(out);
}

// ---- bad input ----------------------------------------------------------------------

// Files the bad-input cases refer to, created in the test's directory.
void write_input_files(const st::TempDir& dir) {
  st::write_text(dir / "good.csv", "t,u_y,u_z\n0,0.1,0.5\n1,0.1,0.5\n2,0.1,0.5\n");
  st::write_text(dir / "not_increasing.csv",
                 "t,u_y,u_z\n0,0.1,0.5\n1,0.1,0.5\n1,0.1,0.5\n2,0.1,0.5\n");
  st::write_text(dir / "decreasing.csv", "t,u_y,u_z\n0,0.1,0.5\n2,0.1,0.5\n1,0.1,0.5\n");
  st::write_text(dir / "wrong_header.csv", "t,u_x,u_z\n0,0.1,0.5\n1,0.1,0.5\n");
  st::write_text(dir / "missing_column.csv", "t,u_y\n0,0.1\n1,0.1\n");
  st::write_text(dir / "nan_value.csv", "t,u_y,u_z\n0,0.1,0.5\n1,nan,0.5\n");
  st::write_text(dir / "one_row.csv", "t,u_y,u_z\n0,0.1,0.5\n");
  st::write_text(dir / "unknown_key.toml", "problem = \"powered_descent_open_loop\"\nfoo = 1\n");
  st::write_text(dir / "no_problem.toml", "T = 1e6\numin = 0.2\n");
  st::write_text(dir / "malformed.toml", "problem = \"powered_descent_open_loop\"\nT = [1.0,\n");
  st::write_text(dir / "wrong_type.toml",
                 "problem = \"powered_descent_open_loop\"\nr0 = \"far\"\n");
}

struct BadInput {
  std::string name;
  std::vector<std::string> args;  // after `simulate`; "@" prefixes a file of the test directory
  std::string needle;             // the key or file the message must name
};

// gtest prints a parameter by this (instead of its bytes).
void PrintTo(const BadInput& c, std::ostream* os) {
  *os << c.name;
}

std::string p0_full(double p01, double p10, double p00 = 100.0, double p11 = 100.0) {
  std::vector<double> P(25, 0.0);
  P[0] = p00;
  P[6] = p11;
  P[12] = 1;
  P[18] = 1;
  P[24] = 1600;
  P[1] = p01;
  P[5] = p10;
  std::string s = "P0=[";
  for (int i = 0; i < 25; ++i) s += (i ? "," : "") + std::to_string(P[i]);
  return s + "]";
}

const std::vector<BadInput>& bad_inputs() {
  static const std::vector<BadInput> cases = {
      {"UnknownKeySet",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "foo=1"},
       "foo"},
      {"UnknownKeyFile", {"@unknown_key.toml", "--control", "@good.csv"}, "foo"},
      {"MissingProblemKey", {"@no_problem.toml", "--control", "@good.csv"}, "problem"},
      {"MalformedToml", {"@malformed.toml", "--control", "@good.csv"}, "malformed.toml"},
      {"WrongTypeInFile", {"@wrong_type.toml", "--control", "@good.csv"}, "r0"},
      {"VectorWrongSize",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "r0=[1,2,3]"},
       "r0"},
      {"P0WrongSize",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "P0=[1,2,3]"},
       "P0"},
      {"P0NotSymmetric",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", p0_full(5, 4)},
       "P0"},
      {"P0IndefiniteDiagonal",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "P0=[100,-1,1,1,1600]"},
       "P0"},
      {"P0IndefiniteFull",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", p0_full(150, 150)},
       "P0"},
      {"P0NotFinite",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set",
        "P0=[1,inf,0,0,0, inf,1,0,0,0, 0,0,1,0,0, 0,0,0,1,0, 0,0,0,0,1]"},
       "P0"},
      {"ControlNotIncreasing",
       {"powered_descent_open_loop", "--control", "@not_increasing.csv"},
       "not_increasing.csv"},
      {"ControlDecreasing",
       {"powered_descent_open_loop", "--control", "@decreasing.csv"},
       "decreasing.csv"},
      {"ControlWrongHeader",
       {"powered_descent_open_loop", "--control", "@wrong_header.csv"},
       "wrong_header.csv"},
      {"ControlMissingColumn",
       {"powered_descent_open_loop", "--control", "@missing_column.csv"},
       "missing_column.csv"},
      {"ControlNotFinite",
       {"powered_descent_open_loop", "--control", "@nan_value.csv"},
       "nan_value.csv"},
      {"ControlOneRow", {"powered_descent_open_loop", "--control", "@one_row.csv"}, "one_row.csv"},
      {"ControlForOtherProblem",
       {"powered_descent_saturated", "--control", "@good.csv"},
       "good.csv"},
      {"NegativeSamples",
       {"powered_descent_open_loop", "--control", "@good.csv", "--samples", "-5"},
       "--samples"},
      {"OneSample",
       {"powered_descent_open_loop", "--control", "@good.csv", "--samples", "1"},
       "--samples"},
      {"ZeroThreads",
       {"powered_descent_open_loop", "--control", "@good.csv", "--samples", "10", "--threads", "0"},
       "--threads"},
      {"StepsNotMultiple",
       {"powered_descent_open_loop", "--control", "@good.csv", "--steps", "1001", "--outputs",
        "11"},
       "--steps"},
      {"ConfigFileMissing", {"@missing.toml", "--control", "@good.csv"}, "missing.toml"},
      {"ConfigIsDirectory", {"@", "--control", "@good.csv"}, "statlin-test-"},
      {"UnknownProblem", {"no_such_problem", "--control", "@good.csv"}, "no_such_problem"},
      {"ControlFileMissing",
       {"powered_descent_open_loop", "--control", "@missing.csv"},
       "missing.csv"},
      {"DispersionBogus",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "dispersion=bogus"},
       "dispersion"},
      {"UminAboveUmax",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "umin=0.9"},
       "umin"},
      {"NumberAsWord",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "T=big"},
       "T"},
      {"ChangeProblem",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set",
        "problem=linear_oscillator"},
       "problem"},
      {"SetWithoutValue",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "mu0"},
       "mu0"},
      {"NegativeMass",
       {"powered_descent_open_loop", "--control", "@good.csv", "--set", "mu0=-1"},
       "mu0"},
  };
  return cases;
}

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

std::vector<std::string> resolve(const std::vector<std::string>& args, const st::TempDir& dir) {
  std::vector<std::string> out{"simulate"};
  for (const auto& a : args) out.push_back(!a.empty() && a[0] == '@' ? dir / a.substr(1) : a);
  return out;
}

TEST_P(CliBadInput, ExitCode2OneLineNamingTheCulpritAndNothingWritten) {
  const BadInput& c = GetParam();
  st::TempDir dir;
  write_input_files(dir);
  // Once with an --out directory that does not exist (it must not be created),
  // once with an empty one created beforehand (it must stay empty).
  for (bool precreate : {false, true}) {
    SCOPED_TRACE(precreate ? "existing empty --out" : "new --out");
    const std::string out = dir / (precreate ? "existing/out" : "fresh/out");
    if (precreate) fs::create_directories(out);
    auto args = resolve(c.args, dir);
    args.push_back("--out");
    args.push_back(out);
    const auto r = st::run_statlin(args, dir);
    EXPECT_EQ(r.code, 2) << r.err;
    const auto lines = st::lines_of(r.err);
    ASSERT_EQ(lines.size(), 1u) << "stderr:\n" << r.err;
    EXPECT_NE(lines[0].find(c.needle), std::string::npos) << lines[0];
    EXPECT_EQ(lines[0].find("internal error"), std::string::npos) << lines[0];
    if (precreate) {
      EXPECT_TRUE(fs::is_empty(out)) << "files were written";
    } else {
      EXPECT_FALSE(fs::exists(out)) << "--out was created";
      EXPECT_FALSE(fs::exists(dir / "fresh")) << "a parent of --out was created";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Simulate, CliBadInput, ::testing::ValuesIn(bad_inputs()),
                         [](const ::testing::TestParamInfo<BadInput>& i) { return i.param.name; });

// IPOPT took linear_solver=ma27 (a registered option) but returned
// Invalid_Option without an iterate (no HSL): the collocation then read
// multipliers that did not exist (an Eigen assertion, SIGABRT).
TEST(Cli, AnIpoptOptionIpoptCannotRunWithIsBadInput) {
  st::TempDir dir;
  const std::string out = dir / "out";
  const auto r = st::run_statlin({"solve", "linear_oscillator", "--nodes", "10", "--ipopt-option",
                                  "linear_solver=ma27", "--out", out},
                                 dir);
  EXPECT_EQ(r.code, 2) << r.err;
  const auto lines = st::lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_EQ(lines[0], "statlin: IPOPT cannot run with the option(s) linear_solver=ma27 "
                      "(Invalid_Option)");
  EXPECT_FALSE(fs::exists(out));
}

// NaN steps were taken as 0 (automatic), a NaN --max-wall as no limit and 0 as
// a path that stops after its first solve.
TEST(Cli, ContinueRefusesNanStepsAndNonPositiveWallTimes) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--first-step", "nan"}, "--first-step, --min-step and --max-step must not be negative"},
      {{"--min-step", "nan"}, "--first-step, --min-step and --max-step must not be negative"},
      {{"--max-step", "nan"}, "--first-step, --min-step and --max-step must not be negative"},
      {{"--max-wall", "nan"}, "--max-wall must be positive"},
      {{"--max-wall", "0"}, "--max-wall must be positive"},
  };
  for (const auto& [flags, message] : cases) {
    SCOPED_TRACE(flags[0] + " " + flags[1]);
    st::TempDir dir;
    const std::string out = dir / "out";
    std::vector<std::string> args = {"continue", "linear_oscillator", "--param", "sigma_scale",
                                     "--from", "1", "--to", "1.2", "--method", "direct"};
    args.insert(args.end(), flags.begin(), flags.end());
    args.insert(args.end(), {"--out", out});
    const auto r = st::run_statlin(args, dir);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err, "statlin: " + message + "\n");
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(Cli, CommandLineErrorsAreOneLineExitCode2) {
  st::TempDir dir;
  write_input_files(dir);
  const std::string out = dir / "out";
  const std::vector<std::vector<std::string>> cases = {
      {"simulate", "powered_descent_open_loop", "--out", out},  // --control missing
      {"simulate", "powered_descent_open_loop", "--control", dir / "good.csv", "--samples", "abc",
       "--out", out},
      {"simulate", "powered_descent_open_loop", "--control", dir / "good.csv", "--bogus", "--out",
       out},
      {"no_such_command"},
      {},
  };
  for (const auto& args : cases) {
    const auto r = st::run_statlin(args, dir);
    EXPECT_EQ(r.code, 2) << ::testing::PrintToString(args) << r.err;
    EXPECT_EQ(st::lines_of(r.err).size(), 1u) << ::testing::PrintToString(args) << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

// ---- accepted overrides ---------------------------------------------------------------

std::vector<double> final_row(const std::string& out) {
  return row_numbers(st::lines_of(st::read_text(out + "/trajectory.csv")).back());
}

TEST(Cli, DispersionDiagonalIsAcceptedAndChangesTheResult) {
  st::TempDir dir;
  // A feedback of the thrust angle on vz, theta + Kd_vz vz = pi/2 + 0.01 (vz + 200),
  // couples vy to vz, so the vy-vz correlation of one Brownian motion (column)
  // changes the y and vy variances against five independent ones (diagonal).
  // P0 = 0 so that the noise, not the initial spread, makes the covariance.
  std::vector<double> nu(10, 0.0);
  nu[0] = 0.5;
  nu[1] = M_PI / 2 + 2.0;
  nu[9] = 0.01;  // Kd_vz
  const std::string control = constant_feedback_control(dir, nu);
  std::vector<double> last[2];
  for (int d = 0; d < 2; ++d) {
    const std::string out = dir / (d ? "diagonal" : "column");
    std::vector<std::string> args = {"simulate",  "powered_descent_saturated",
                                     "--control", control,
                                     "--set",     "P0=[0,0,0,0,0]",
                                     "--out",     out};
    if (d) args.insert(args.end(), {"--set", "dispersion=diagonal"});  // a bare word
    const auto r = st::run_statlin(args, dir);
    ASSERT_EQ(r.code, 0) << r.err;
    last[d] = final_row(out);
  }
  // Final std of y (P_y_y at offset 6) and vy (P_vy_vy at offset 15): about 5% apart.
  for (int idx : {6, 15}) {
    const double s_col = std::sqrt(last[0][idx]), s_diag = std::sqrt(last[1][idx]);
    EXPECT_GT(s_col, 0.0);
    EXPECT_GT(std::abs(s_col - s_diag), 0.01 * s_col) << idx << ": " << s_col << " vs " << s_diag;
  }
  // P_vy_vz (offset 16) is driven by the cross term of the column model only.
  EXPECT_GT(std::abs(last[0][16]), 10.0 * std::abs(last[1][16]));

  // In the open-loop problem the axes are coupled only through the mass, so
  // the variances are the same for both dispersions and the noise's cross
  // term shows up in P_vy_vz only (0.047087 vs 0.047062); a quoted string
  // works the same as the bare word.
  const std::string ref = st::write_reference_control(dir);
  double pvz[2];
  for (int d = 0; d < 2; ++d) {
    const std::string out = dir / (d ? "ol_diagonal" : "ol_column");
    std::vector<std::string> args = {
        "simulate", "powered_descent_open_loop_as_printed", "--control", ref, "--out", out};
    if (d) args.insert(args.end(), {"--set", "dispersion=\"diagonal\""});
    const auto r = st::run_statlin(args, dir);
    ASSERT_EQ(r.code, 0) << r.err;
    pvz[d] = final_row(out)[16];
  }
  EXPECT_GT(std::abs(pvz[0] - pvz[1]), 1e-4 * std::abs(pvz[0]));
}

TEST(Cli, SetOverridesAndTomlFilesAreApplied) {
  st::TempDir dir;
  const std::string ref = st::write_reference_control(dir);
  st::write_text(dir / "cfg.toml", "problem = \"powered_descent_open_loop\"\nmu0 = 41000\n");
  const std::string out = dir / "out";
  const auto r =
      st::run_statlin({"simulate", dir / "cfg.toml", "--control", ref, "--set", "r0=[900, 4000]",
                       "--set", "P0=[25, 25, 1, 1, 100]", "--out", out},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto first = row_numbers(st::lines_of(st::read_text(out + "/trajectory.csv"))[1]);
  EXPECT_EQ(first[1], 900.0);
  EXPECT_EQ(first[5], 41000.0);
  EXPECT_EQ(first[6], 25.0);
  EXPECT_EQ(first[20], 100.0);
}

// ---- solver failure -------------------------------------------------------------------

// --ipopt-option goes to IPOPT after statlin's own options: max_iter=3 overrides
// --max-iter's default (3000), so the solve stops unconverged after 3 iterations.
// A name IPOPT does not know, or a value of the wrong type, is bad input.
TEST(Cli, IpoptOptionIsAppliedLastAndChecked) {
  st::TempDir dir;
  const std::string out = dir / "out";
  const auto r = st::run_statlin({"solve", "powered_descent_open_loop", "--nodes", "11",
                                  "--ipopt-option", "max_iter=3", "--out", out},
                                 dir);
  EXPECT_EQ(r.code, 1) << r.err;
  const auto sol = nlohmann::json::parse(st::read_text(out + "/solution.json"));
  EXPECT_EQ(sol["converged"], false);
  EXPECT_EQ(sol["iterations"], 3);
  for (const auto& [option, needle] :
       std::vector<std::pair<std::string, std::string>>{{"max_iter=two", "max_iter"},
                                                        {"tol=1e-8x", "tol"},
                                                        {"no_such_option=1", "no_such_option"},
                                                        {"mu_strategy=sideways", "mu_strategy"},
                                                        {"max_iter", "name=value"}}) {
    SCOPED_TRACE(option);
    const std::string bad = dir / "bad";
    const auto b = st::run_statlin(
        {"solve", "double_integrator", "--nodes", "11", "--ipopt-option", option, "--out", bad},
        dir);
    EXPECT_EQ(b.code, 2) << b.err;
    const auto lines = st::lines_of(b.err);
    ASSERT_EQ(lines.size(), 1u) << b.err;
    EXPECT_NE(lines[0].find(needle), std::string::npos) << lines[0];
    EXPECT_FALSE(fs::exists(bad));
  }
}

TEST(Cli, ScotchOrderingIsRepeatable) {
  // SCOTCH 7 orders on several threads unless told otherwise, and its
  // orderings then vary from run to run (this 40-node solve gave three
  // different trajectories in four runs before statlin pinned it to one).
  st::TempDir dir;
  std::string first;
  for (int run = 0; run < 3; ++run) {
    const std::string out = dir / ("run" + std::to_string(run));
    const auto r = st::run_statlin({"solve", "powered_descent_open_loop", "--nodes", "40",
                                    "--ipopt-option", "mumps_pivot_order=3", "--out", out},
                                   dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string trajectory = st::read_text(out + "/trajectory.csv");
    if (run == 0)
      first = trajectory;
    else
      EXPECT_EQ(trajectory, first) << "run " << run;
  }
}

TEST(Cli, SolverFailureExitCode1AtTime) {
  st::TempDir dir;
  const std::string ref = st::write_reference_control(dir);
  const std::string out = dir / "out";
  // 100 kg of vehicle burn out within a second under the reference thrust.
  const auto r = st::run_statlin(
      {"simulate", "powered_descent_open_loop", "--control", ref, "--set", "mu0=100", "--out", out},
      dir);
  EXPECT_EQ(r.code, 1) << r.err;
  const auto lines = st::lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_NE(lines[0].find("at t ="), std::string::npos) << lines[0];
  EXPECT_EQ(lines[0].find("internal error"), std::string::npos) << lines[0];
  expect_no_temporary_files(out);
  expect_no_temporary_files(dir.path());
}

}  // namespace
}  // namespace statlin::testing
