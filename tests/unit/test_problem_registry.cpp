// The problem registry and the model contract (problems/registry.hpp,
// model/model_hooks.hpp): the `# continuable` tags, the checks of a problem's
// defaults, registration, the defaults of the optional hooks, and the refusal
// of data that do not fit the model (a G whose noise Monte Carlo would drop).
// Nothing here adds a name to the registry: the command-line tests compare
// it with the program's.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/linear_oscillator.hpp"
#include "problems/noisy_unicycle.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// Only the required members: every optional hook takes its default.
struct MinimalModel {
  static constexpr int nx = 2, nu = 2, nw_max = 2;
  static constexpr bool stochastic = true;
  ProblemData d;
  explicit MinimalModel(std::optional<int> nw = std::nullopt) {
    d.name = "minimal";
    d.state_names = {"a", "b"};
    d.control_names = {"p", "q"};
    d.m0 = Eigen::Vector2d(0.5, -1.0);
    d.P0 = 0.1 * Eigen::Matrix2d::Identity();
    d.Q = d.Qf = Eigen::Matrix2d::Identity();
    d.u_lower = Eigen::Vector2d::Constant(-1.0);
    d.u_upper = Eigen::Vector2d::Constant(1.0);
    d.u_guess = Eigen::Vector2d(0.3, -0.4);
    d.nw = nw;
  }
  explicit MinimalModel(const Config&) : MinimalModel() {}
  const ProblemData& data() const { return d; }
  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    dx[0] = x[1] + u[0];
    dx[1] = -x[0] * x[0] + u[1];
  }
  // Row-major 2 x 2: G = [[0.1, 0], [0, 0.2]].
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = T(0.1);
    g[1] = T(0.0);
    g[2] = T(0.0);
    g[3] = T(0.2);
  }
};

const char* kMinimalToml = R"(problem = "minimal"
scale = 1.0      # continuable: a number
label = "a # b"  # a string
nodes = 20
)";

TEST(ProblemRegistry, TaggedKeysAreTheKeysWhoseCommentStartsWithTheTag) {
  const std::string toml = R"(problem = "x"
a = 1.0            # continuable
b = 2              # continuable: with an explanation
c = "not # here"   # continuable
d = 3              # not continuable
e = 4              # continuables
# f = 5            # continuable (a commented-out line)
g = [1.0, 2.0]
  h = 1 #continuable
i = "# continuable"
)";
  EXPECT_EQ(tagged_keys(toml, "continuable"), (std::vector<std::string>{"a", "b", "c", "h"}));
  EXPECT_TRUE(tagged_keys("", "continuable").empty());
}

TEST(ProblemRegistry, EveryRegisteredProblemReadsItsContinuableKeysFromItsToml) {
  for (const auto& e : problem_registry()) {
    EXPECT_EQ(e.continuable, tagged_keys(e.default_config, "continuable")) << e.name;
    EXPECT_FALSE(e.continuable.empty()) << e.name;
  }
}

TEST(ProblemRegistry, TheRegistryIsSortedByNameAndHasTheBuiltInProblems) {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  for (const char* n :
       {"double_integrator", "linear_oscillator", "noisy_unicycle", "powered_descent_chance",
        "powered_descent_open_loop", "powered_descent_saturated"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
}

std::string message_of(const ProblemEntry& e) {
  try {
    (void)checked_entry(e);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(ProblemRegistry, CheckedEntryNamesWhatTheDefaultsLack) {
  const ProblemEntry ok = problem_entry<MinimalModel>("minimal", "a test model", kMinimalToml);
  EXPECT_EQ(checked_entry(ok).continuable, std::vector<std::string>{"scale"});
  auto with_toml = [&](const std::string& toml) {
    ProblemEntry e = ok;
    e.default_config = toml;
    return message_of(e);
  };
  EXPECT_EQ(with_toml("problem = \"minimal\"\nscale = 1.0 # continuable\nnodes = 20\n"), "");
  EXPECT_NE(with_toml("problem = \"minimal\"\nscale = 1.0\n").find("needs the key 'nodes'"),
            std::string::npos);
  EXPECT_NE(with_toml("problem = \"other\"\nnodes = 20\n").find("problem = \"minimal\""),
            std::string::npos);
  EXPECT_NE(with_toml("nodes = 20\n").find("problem = \"minimal\""), std::string::npos);
  EXPECT_NE(with_toml("").find("problems/configs/minimal.toml"), std::string::npos);
  EXPECT_NE(with_toml("problem = \"minimal\"\nnodes = 20\nx = \"a\" # continuable\n")
                .find("'x' is tagged continuable but is not a number"),
            std::string::npos);
}

TEST(ProblemRegistry, RegisteringAgainIsHarmlessAndAClashIsRefused) {
  const std::size_t before = problem_registry().size();
  const std::string toml = find_problem("linear_oscillator").default_config;
  EXPECT_NO_THROW(register_problem<LinearOscillator>("linear_oscillator", "again", toml));
  EXPECT_THROW(register_problem<NoisyUnicycle>("linear_oscillator", "a clash", toml),
               std::logic_error);
  EXPECT_EQ(problem_registry().size(), before);
  EXPECT_EQ(find_problem("linear_oscillator").summary,
            "damped oscillator with additive noise (SL is exact)");
}

TEST(ModelHooks, OptionalHooksTakeTheirDefaults) {
  static_assert(check_model<MinimalModel>());
  static_assert(model_nc<MinimalModel>() == 0);
  const auto ocp = make_ocp(MinimalModel());
  ASSERT_NE(ocp, nullptr);
  EXPECT_EQ(ocp->nc(), 0);
  EXPECT_EQ(ocp->nw(), 2) << "nw unset: every column of G";
  const Eigen::VectorXd z = ocp->initial_state();
  const double u[2] = {0.3, -0.4};
  const double m[2] = {0.5, -1.0};
  // Cost: only the library's trace terms (tr(Q P0) = 0.2 with Q = I).
  const auto run = ocp->running_terms(z.data(), u);
  EXPECT_EQ(run.L, 0.0);
  EXPECT_EQ(run.R, 0.0);
  EXPECT_DOUBLE_EQ(run.trQP, 0.2);
  EXPECT_EQ(ocp->terminal_terms(z.data()).psi, 0.0);
  // sde_drift = f, control norms = |u|_2, export and import the identity.
  double b[2], fx[2];
  ocp->sde_drift(m, u, b);
  MinimalModel().f(m, u, fx);
  EXPECT_EQ(b[0], fx[0]);
  EXPECT_EQ(b[1], fx[1]);
  EXPECT_DOUBLE_EQ(ocp->control_norm(m, u), 0.5);
  EXPECT_DOUBLE_EQ(ocp->applied_control_norm(m, u), 0.5);
  double out[2];
  ocp->export_control(z.data(), u, out);
  EXPECT_EQ(out[0], u[0]);
  EXPECT_EQ(out[1], u[1]);
  ocp->import_control(z.data(), u, out);
  EXPECT_EQ(out[1], u[1]);
  // The entry: default accessibility sampling (no path constraints: no filter).
  const ProblemEntry e = problem_entry<MinimalModel>("minimal", "", kMinimalToml);
  EXPECT_TRUE(e.exported_form_setting.empty());
  const Config c = Config::from_toml(kMinimalToml, "test");
  const AccessibilityProblem acc = e.accessibility(c);
  EXPECT_EQ(acc.fields->nx(), 2);
  EXPECT_FALSE(static_cast<bool>(acc.sampling.admissible));
}

// The trap of a G with more active columns than data().nw says: the SL would
// have noise that Monte Carlo drops. Refused when the OCP is built.
TEST(ModelHooks, NoiseThatMonteCarloWouldDropIsRefused) {
  EXPECT_EQ(make_ocp(MinimalModel(2))->nw(), 2);
  for (int nw : {0, 1}) {
    try {
      (void)make_ocp(MinimalModel(nw));
      ADD_FAILURE() << "nw = " << nw << " accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("problem 'minimal': data().nw = " + std::to_string(nw)),
                std::string::npos)
          << what;
      EXPECT_NE(what.find("Monte Carlo would drop that noise"), std::string::npos) << what;
    }
  }
  EXPECT_THROW((void)make_ocp(MinimalModel(3)), InputError);
}

TEST(ModelHooks, DataThatDoNotFitTheDimensionsAreRefusedNamingTheField) {
  auto message = [](auto&& edit) {
    MinimalModel model;
    edit(model.d);
    try {
      (void)make_ocp(model);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([](ProblemData& d) { d.m0 = Eigen::Vector3d::Zero(); }).find("data().m0"),
            std::string::npos);
  EXPECT_NE(message([](ProblemData& d) { d.Q.resize(0, 0); }).find("data().Q is 0 x 0"),
            std::string::npos);
  EXPECT_NE(message([](ProblemData& d) { d.u_guess.resize(1); }).find("data().u_guess"),
            std::string::npos);
  EXPECT_NE(message([](ProblemData& d) { d.state_names.pop_back(); }).find("data().state_names"),
            std::string::npos);
  EXPECT_NE(message([](ProblemData& d) {
              d.target = {{2, 0.0}};
            }).find("data().target"),
            std::string::npos);
  EXPECT_EQ(message([](ProblemData&) {}), "");
}

// The feedback problems name the setting under which the solver's control is
// the exported one; in_exported_form applies it, and is the identity when it holds.
TEST(ProblemRegistry, InExportedFormAppliesTheModelsSetting) {
  const ProblemInstance deviation = load_problem("powered_descent_saturated", {});
  EXPECT_EQ(deviation.entry.exported_form_setting, "feedback_form=absolute");
  const ProblemInstance exported = in_exported_form(deviation);
  EXPECT_EQ(exported.config.string("feedback_form"), "absolute");
  EXPECT_NE(exported.ocp, deviation.ocp);
  const ProblemInstance again = in_exported_form(exported);
  EXPECT_EQ(again.ocp, exported.ocp);
  const ProblemInstance plain = load_problem("noisy_unicycle", {});
  EXPECT_EQ(in_exported_form(plain).ocp, plain.ocp);
}

// A program named after its problem, run from its own folder (the install
// test's example): the registered name is the problem, `./name` the file.
TEST(ProblemRegistry, ARegisteredNameWinsOverAFileOfThatName) {
  const std::filesystem::path cwd = std::filesystem::current_path();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("statlin-registry-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "noisy_unicycle") << "not = [a TOML file\n";
  std::filesystem::current_path(dir);
  std::optional<ProblemInstance> by_name;
  bool file_refused = false;
  try {
    by_name = load_problem("noisy_unicycle", {});
  } catch (const InputError&) {
  }
  try {
    load_problem("./noisy_unicycle", {});
  } catch (const InputError&) {
    file_refused = true;
  }
  std::filesystem::current_path(cwd);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(by_name.has_value());
  EXPECT_EQ(by_name->entry.name, "noisy_unicycle");
  EXPECT_TRUE(file_refused);
}

}  // namespace
}  // namespace statlin::testing
