// The vectorised Monte Carlo: lanes::Pack's functions against long double,
// LaneStreams' normals against the normal distribution and against
// SampleStream, the problems' lane drift and dispersion against their double
// ones, and a sample's numbers independent of its lane and of the padding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "core/lanes.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "montecarlo/random.hpp"
#include "ocp/sde_lanes.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

using lanes::kWidth;
using lanes::Pack;

// |got - ref| in units of the last place of ref rounded to double.
double ulps(double got, long double ref) {
  const double r = std::fabs(static_cast<double>(ref));
  const double ulp = std::nextafter(r, INFINITY) - r;
  return static_cast<double>(std::fabs(static_cast<long double>(got) - ref) / ulp);
}

constexpr long double kPi = 3.141592653589793238462643383279502884L;

// The uniforms Monte Carlo feeds log and sincos_turns: (k + 1/2) 2^-53.
Pack random_uniforms(std::mt19937_64& g) {
  Pack u;
  for (int l = 0; l < kWidth; ++l) u.set(l, (static_cast<double>(g() >> 11) + 0.5) * 0x1p-53);
  return u;
}

TEST(Lanes, LogIsWithinOneUlp) {
  std::mt19937_64 g(1);
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    Pack u = random_uniforms(g);
    if (n % 4 == 0) u.set(0, std::ldexp(u[0], -(n % 50)));  // down to 2^-103: every binade
    const Pack y = log(u);
    for (int l = 0; l < kWidth; ++l)
      worst = std::max(worst, ulps(y[l], std::log(static_cast<long double>(u[l]))));
  }
  // Smallest and largest uniforms.
  const Pack ends(0x1p-54);
  EXPECT_LE(ulps(log(ends)[0], std::log(static_cast<long double>(0x1p-54))), 1.0);
  const Pack top(1.0 - 0x1p-54);
  EXPECT_LE(ulps(log(top)[0], std::log(static_cast<long double>(1.0 - 0x1p-54))), 1.0);
  EXPECT_LE(worst, 1.0);
  std::printf("lanes::log: max error %.3f ulp over 8e5 arguments\n", worst);
}

TEST(Lanes, SinCosOfTurnsAreWithinTwoUlps) {
  // The reference reduces u by the nearest quarter exactly, as any correct
  // evaluation may (sin(2 pi (t + q/4)) is a signed sin or cos of 2 pi t),
  // then evaluates in long double: 2 pi u itself would lose the accuracy
  // near the zeros of sin and cos.
  std::mt19937_64 g(2);
  double worst_s = 0.0, worst_c = 0.0;
  for (int n = 0; n < 200000; ++n) {
    const Pack u = random_uniforms(g);
    Pack s, c;
    lanes::sincos_turns(u, s, c);
    for (int l = 0; l < kWidth; ++l) {
      const long double q = std::rint(4.0L * u[l]);
      const long double t = static_cast<long double>(u[l]) - q / 4;
      const long double S = std::sin(2 * kPi * t), C = std::cos(2 * kPi * t);
      const int quadrant = static_cast<int>(q) & 3;
      const long double rs = quadrant == 0 ? S : quadrant == 1 ? C : quadrant == 2 ? -S : -C;
      const long double rc = quadrant == 0 ? C : quadrant == 1 ? -S : quadrant == 2 ? -C : S;
      worst_s = std::max(worst_s, ulps(s[l], rs));
      worst_c = std::max(worst_c, ulps(c[l], rc));
    }
  }
  EXPECT_LE(worst_s, 2.0);
  EXPECT_LE(worst_c, 2.0);
  std::printf("lanes::sincos_turns: max error sin %.3f, cos %.3f ulp over 8e5 arguments\n", worst_s,
              worst_c);
}

TEST(Lanes, SinCosAreWithinTwoUlps) {
  // Angles of the size a feedback law's thrust angle takes (|a| < 20), and
  // near multiples of pi/2 where the reduction matters most.
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> angle(-20.0, 20.0), offset(-1e-3, 1e-3);
  double worst_s = 0.0, worst_c = 0.0;
  for (int n = 0; n < 200000; ++n) {
    Pack a;
    for (int l = 0; l < kWidth; ++l)
      a.set(l, l == 0 ? std::rint(angle(g)) * static_cast<double>(kPi / 2) + offset(g) : angle(g));
    Pack s, c;
    lanes::sincos(a, s, c);
    for (int l = 0; l < kWidth; ++l) {
      worst_s = std::max(worst_s, ulps(s[l], std::sin(static_cast<long double>(a[l]))));
      worst_c = std::max(worst_c, ulps(c[l], std::cos(static_cast<long double>(a[l]))));
    }
    EXPECT_EQ(sin(a)[1], s[1]);
    EXPECT_EQ(cos(a)[1], c[1]);
  }
  EXPECT_LE(worst_s, 2.0);
  EXPECT_LE(worst_c, 2.0);
  std::printf("lanes::sincos: max error sin %.3f, cos %.3f ulp over 8e5 arguments\n", worst_s,
              worst_c);
}

TEST(Lanes, MinMaxAreStdMinMax) {
  const double values[] = {-1.0, 0.0, -0.0, 2.5, NAN};
  for (double a : values)
    for (double b : values) {
      const Pack pa(a), pb(b);
      const double mx = max(pa, pb)[2], mn = min(pa, pb)[2];
      const double smx = std::max(a, b), smn = std::min(a, b);
      EXPECT_EQ(std::signbit(mx), std::signbit(smx));
      EXPECT_TRUE(mx == smx || (std::isnan(mx) && std::isnan(smx))) << a << " " << b;
      EXPECT_TRUE(mn == smn || (std::isnan(mn) && std::isnan(smn))) << a << " " << b;
    }
}

// ---- the streams ------------------------------------------------------------------

TEST(LaneStreams, UniformsAreSampleStreamsBitForBit) {
  const std::uint64_t ids[kWidth] = {0, 17, 3, 1ull << 40};
  LaneStreams lanes(99, ids);
  std::vector<SampleStream> scalar;
  for (std::uint64_t id : ids) scalar.emplace_back(99, id);
  for (int n = 0; n < 10000; ++n) {
    const Pack u = lanes.uniform();
    for (int l = 0; l < kWidth; ++l) ASSERT_EQ(u[l], scalar[l].uniform()) << n << " " << l;
  }
}

TEST(LaneStreams, NormalsAreSampleStreamsUpToRounding) {
  // The same uniforms paired the same way; only log, sin, cos round differently.
  const std::uint64_t ids[kWidth] = {5, 6, 7, 8};
  LaneStreams lanes(3, ids);
  std::vector<SampleStream> scalar;
  for (std::uint64_t id : ids) scalar.emplace_back(3, id);
  double worst = 0.0;
  for (int n = 0; n < 20000; ++n) {
    const Pack z = lanes.normal();
    for (int l = 0; l < kWidth; ++l) {
      const double ref = scalar[l].normal();
      worst = std::max(worst, std::abs(z[l] - ref) / (1.0 + std::abs(ref)));
    }
  }
  EXPECT_LT(worst, 1e-14);
}

TEST(LaneStreams, ALaneDependsOnlyOnItsSample) {
  const std::uint64_t a[kWidth] = {10, 11, 12, 13}, b[kWidth] = {13, 12, 12, 10};
  LaneStreams la(7, a), lb(7, b);
  for (int n = 0; n < 1000; ++n) {
    const Pack x = la.normal(), y = lb.normal();
    ASSERT_EQ(x[0], y[3]);
    ASSERT_EQ(x[2], y[1]);
    ASSERT_EQ(x[2], y[2]);
    ASSERT_EQ(x[3], y[0]);
  }
}

// Phi(x) = erfc(-x / sqrt 2) / 2.
double normal_cdf(double x) {
  return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

TEST(LaneStreams, NormalsFollowTheNormalDistribution) {
  // n = 4 x 100000 normals (lanes of one pack of streams): 4-sigma bounds on
  // the first four moments (Var 1/n, 2/n, 15/n, 96/n), and the
  // Kolmogorov–Smirnov distance against Phi below its 0.1% critical value
  // 1.949 / sqrt(n), per lane and for all lanes together.
  const std::uint64_t ids[kWidth] = {0, 1, 2, 3};
  LaneStreams rng(2024, ids);
  const int per_lane = 100000;
  std::vector<std::vector<double>> x(kWidth);
  for (int n = 0; n < per_lane; ++n) {
    const Pack z = rng.normal();
    for (int l = 0; l < kWidth; ++l) x[l].push_back(z[l]);
  }
  auto ks = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const double n = static_cast<double>(v.size());
    double d = 0.0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double F = normal_cdf(v[i]);
      d = std::max({d, F - i / n, (i + 1) / n - F});
    }
    return d;
  };
  std::vector<double> all;
  for (int l = 0; l < kWidth; ++l) {
    EXPECT_LT(ks(x[l]), 1.949 / std::sqrt(static_cast<double>(per_lane))) << "lane " << l;
    all.insert(all.end(), x[l].begin(), x[l].end());
  }
  const double N = static_cast<double>(all.size());
  EXPECT_LT(ks(all), 1.949 / std::sqrt(N));
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (double v : all) s1 += v, s2 += v * v, s3 += v * v * v, s4 += v * v * v * v;
  EXPECT_LT(std::abs(s1 / N), 4.0 * std::sqrt(1.0 / N));
  EXPECT_LT(std::abs(s2 / N - 1.0), 4.0 * std::sqrt(2.0 / N));
  EXPECT_LT(std::abs(s3 / N), 4.0 * std::sqrt(15.0 / N));
  EXPECT_LT(std::abs(s4 / N - 3.0), 4.0 * std::sqrt(96.0 / N));
  // Lanes are uncorrelated with one another.
  for (int l = 1; l < kWidth; ++l) {
    double c = 0;
    for (int n = 0; n < per_lane; ++n) c += x[0][n] * x[l][n];
    EXPECT_LT(std::abs(c / per_lane), 4.0 / std::sqrt(static_cast<double>(per_lane))) << l;
  }
}

// ---- every registered problem: lanes against doubles ---------------------------------------

std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

class ProblemLanes : public ::testing::TestWithParam<std::string> {};

TEST_P(ProblemLanes, DriftDispersionAndStepsEqualTheDoubleOnesToRounding) {
  const auto p = load_problem(GetParam(), {});
  const Ocp& ocp = *p.ocp;
  const ProblemData& d = ocp.data();
  const int nx = ocp.nx(), nu = ocp.nu(), nw_max = ocp.nw_max(), nw = ocp.nw();
  // Four states about m0 (spread by P0's standard deviations and 10% of |m0|)
  // and the exported guess control, perturbed per lane.
  std::mt19937_64 g(11);
  std::normal_distribution<double> normal;
  std::vector<double> u0(nu);
  ocp.export_control(d.m0.data(), d.u_guess.data(), u0.data());
  std::vector<Pack> x(nx), u(nu), b(nx), G(static_cast<std::size_t>(nx) * nw_max);
  for (int l = 0; l < kWidth; ++l) {
    for (int i = 0; i < nx; ++i)
      x[i].set(l, d.m0(i) + normal(g) * (std::sqrt(std::max(0.0, d.P0(i, i))) +
                                         0.1 * std::abs(d.m0(i)) + 0.01));
    for (int i = 0; i < nu; ++i) u[i].set(l, u0[i] * (1.0 + 0.01 * normal(g)) + 0.001 * normal(g));
  }
  sde_drift_lanes(ocp, x.data(), u.data(), b.data());
  dispersion_lanes(ocp, x.data(), u.data(), G.data());
  std::vector<double> xl(nx), ul(nu), bl(nx), Gl(G.size());
  for (int l = 0; l < kWidth; ++l) {
    for (int i = 0; i < nx; ++i) xl[i] = x[i][l];
    for (int i = 0; i < nu; ++i) ul[i] = u[i][l];
    ocp.sde_drift(xl.data(), ul.data(), bl.data());
    ocp.dispersion(xl.data(), ul.data(), Gl.data());
    double scale = 0.0;
    for (double v : bl) scale = std::max(scale, std::abs(v));
    for (int i = 0; i < nx; ++i)
      EXPECT_LE(std::abs(b[i][l] - bl[i]), 8 * DBL_EPSILON * scale) << "lane " << l << " dx " << i;
    for (std::size_t i = 0; i < Gl.size(); ++i)
      EXPECT_LE(std::abs(G[i][l] - Gl[i]), 4 * DBL_EPSILON * std::abs(Gl[i])) << "G " << i;
  }
  // 20 Euler–Maruyama steps with the lane kernel and with the doubles.
  const int steps = 20;
  const double dt = d.tf.value / 1000.0;
  std::vector<double> us(static_cast<std::size_t>(nu) * steps);
  for (int k = 0; k < steps; ++k)
    for (int i = 0; i < nu; ++i) us[k * nu + i] = u0[i];
  std::vector<Pack> dW(static_cast<std::size_t>(std::max(nw, 1)) * steps);
  for (auto& w : dW)
    for (int l = 0; l < kWidth; ++l) w.set(l, std::sqrt(dt) * normal(g));
  std::vector<Pack> xe = x;
  euler_maruyama_lanes(ocp, xe.data(), us.data(), steps, nw, dt, dW.data());
  for (int l = 0; l < kWidth; ++l) {
    for (int i = 0; i < nx; ++i) xl[i] = x[i][l];
    for (int k = 0; k < steps; ++k) {
      ocp.sde_drift(xl.data(), us.data() + k * nu, bl.data());
      ocp.dispersion(xl.data(), us.data() + k * nu, Gl.data());
      for (int r = 0; r < nx; ++r) {
        double noise = 0.0;
        for (int w = 0; w < nw; ++w) noise += Gl[r * nw_max + w] * dW[k * nw + w][l];
        xl[r] += bl[r] * dt + noise;
      }
    }
    for (int i = 0; i < nx; ++i)
      EXPECT_LE(std::abs(xe[i][l] - xl[i]), 64 * DBL_EPSILON * (std::abs(xl[i]) + 1.0))
          << "lane " << l << " x " << i;
  }
  // The built-in problems all have their own lane functions.
  EXPECT_NE(own_sde_lanes(ocp), nullptr);
}

INSTANTIATE_TEST_SUITE_P(Problems, ProblemLanes, ::testing::ValuesIn(problem_names()),
                         [](const auto& info) { return info.param; });

// ---- the engine ------------------------------------------------------------------

MonteCarloResult run(const Ocp& ocp, long samples, bool use_lanes, int threads = 1) {
  MonteCarloOptions o;
  o.samples = samples;
  o.seed = 42;
  o.threads = threads;
  o.steps = 400;
  o.outputs = 5;
  o.paths = samples;
  o.lanes = use_lanes;
  return run_monte_carlo(ocp, 20.0, ControlLaw::constant(Eigen::Vector2d(0.05, 0.55)), o);
}

TEST(LaneMonteCarlo, ASampleDoesNotDependOnThePaddingOfItsGroup) {
  // 37 samples: the last group is sample 36 and three copies of it; with 38
  // it is 36, 37 and two copies of 37. Sample 36's path is the same.
  const auto p = load_problem("powered_descent_open_loop", {"dispersion=diagonal"});
  const auto a = run(*p.ocp, 37, true), b = run(*p.ocp, 38, true);
  for (long i = 0; i < 37; ++i) {
    ASSERT_EQ(0.0, (a.path_states[i] - b.path_states[i]).cwiseAbs().maxCoeff()) << i;
    ASSERT_EQ(0.0, (a.path_control_norm.row(i) - b.path_control_norm.row(i)).cwiseAbs().maxCoeff());
  }
  // Every sample is a different path.
  for (long i = 1; i < 38; ++i) EXPECT_NE(b.path_states[i](0, 4), b.path_states[i - 1](0, 4));
}

TEST(LaneMonteCarlo, LanesAndTheScalarEngineSampleTheSameLawUpToRounding) {
  // Problem 5's lane functions are its double formulas, so the two engines
  // differ only by the rounding of the normals (lanes::log, sincos_turns
  // against std::log, sin, cos) and of x0 = m0 + L xi: tiny differences that
  // the Euler–Maruyama map carries to tf without growing beyond 1e-9 relative.
  const auto p = load_problem("powered_descent_open_loop", {});
  const auto a = run(*p.ocp, 21, true), b = run(*p.ocp, 21, false);
  for (long i = 0; i < 21; ++i) {
    const double scale = b.path_states[i].cwiseAbs().maxCoeff();
    EXPECT_LE((a.path_states[i] - b.path_states[i]).cwiseAbs().maxCoeff(), 1e-9 * scale) << i;
  }
}

}  // namespace
}  // namespace statlin::testing
