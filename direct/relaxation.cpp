#include "direct/relaxation.hpp"

#include <algorithm>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"

namespace statlin {

InitialGuess relaxed_guess(const RelaxedOcp& relaxed, const InitialGuess& original, int nodes,
                           double split) {
  const int n = relaxed.original().nu();
  const auto M = static_cast<int>(original.s.size());
  if (nodes < 2 || M < 2 || original.u.rows() != n)
    throw InputError("relaxed guess: needs an original guess with at least two nodes");
  // Each original control on [s_j, s_{j+1}] as the solution meant it.
  std::vector<double> mid(M - 1), length(M - 1);
  Eigen::MatrixXd U(n, M - 1);
  for (int j = 0; j + 1 < M; ++j) {
    mid[j] = (original.s[j] + original.s[j + 1]) / 2;
    length[j] = original.s[j + 1] - original.s[j];
    U.col(j) = guess_control(original, mid[j]);
  }
  Eigen::VectorXd spread =
      (U.colwise() - U.rowwise().mean()).rowwise().norm() / std::sqrt(static_cast<double>(M - 1));
  // Floored relative to each control's size, so that a control resting near 0
  // (an unused gain at 1e-9) does not split intervals on its noise.
  for (int i = 0; i < n; ++i)
    spread(i) = std::max(spread(i), 1e-6 * std::max(1.0, U.row(i).cwiseAbs().maxCoeff()));
  auto distance = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a - b).cwiseQuotient(spread).norm();
  };

  InitialGuess g;
  g.control_interpolation = Interpolation::piecewise_constant;
  g.tf = original.tf;
  g.z.resize(original.z.rows(), nodes);
  g.u.resize(relaxed.nu(), nodes);
  for (int k = 0; k < nodes; ++k) {
    const double s = static_cast<double>(k) / (nodes - 1);
    g.s.push_back(s);
    g.z.col(k) = guess_state(original, s);
  }
  for (int k = 0; k + 1 < nodes; ++k) {
    const double a = g.s[k], b = g.s[k + 1];
    // The original intervals meeting [a, b], with their overlaps as weights.
    std::vector<int> in;
    std::vector<double> w;
    for (int j = 0; j + 1 < M; ++j) {
      const double overlap = std::min(b, original.s[j + 1]) - std::max(a, original.s[j]);
      if (overlap > 1e-12 * (b - a)) in.push_back(j), w.push_back(overlap);
    }
    if (in.empty()) in.push_back(0), w.push_back(1.0);  // unreachable for a grid covering [0, 1]
    int ia = in[0], ib = in[0];
    double far = -1.0;
    for (int p : in)
      for (int q : in)
        if (const double d = distance(U.col(p), U.col(q)); d > far) far = d, ia = p, ib = q;
    Eigen::VectorXd ua = Eigen::VectorXd::Zero(n), ub = Eigen::VectorXd::Zero(n);
    double wa = 0.0, wb = 0.0;
    for (std::size_t i = 0; i < in.size(); ++i) {
      const Eigen::VectorXd& u = U.col(in[i]);
      if (far < split || distance(u, U.col(ia)) <= distance(u, U.col(ib)))
        ua += w[i] * u, wa += w[i];
      else
        ub += w[i] * u, wb += w[i];
    }
    ua /= wa;
    g.u.col(k) = relaxed.lift(ua.data());
    if (wb > 0) {
      g.u.col(k).segment(n, n) = ub / wb;
      g.u(relaxed.alpha_index(), k) = wa / (wa + wb);
    }
  }
  g.u.col(nodes - 1) = g.u.col(nodes - 2);
  return g;
}

ControlLaw chattering_law(const RelaxedOcp& relaxed, const DirectSolution& solution, int pieces) {
  const int n = relaxed.original().nu(), N = static_cast<int>(solution.s.size());
  if (pieces < 1 || N < 2 || solution.u.rows() != relaxed.nu())
    throw InputError("chattering law: needs a relaxed solution and at least one piece");
  if (solution.control_interpolation != Interpolation::piecewise_constant)
    throw InputError("chattering law: needs controls held on each interval (trapezoidal-hold)");
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_constant;
  std::vector<Eigen::VectorXd> values;
  law.knots.push_back(0.0);
  auto piece = [&](double end, const Eigen::VectorXd& u) {
    // A piece shorter than rounding is dropped (alpha at 0 or 1), one equal to
    // the last is merged into it: knots are switches.
    if (end - law.knots.back() <= 1e-12) return;
    if (!values.empty() && values.back() == u) {
      law.knots.back() = end;
      return;
    }
    law.knots.push_back(end);
    values.push_back(u);
  };
  for (int k = 0; k + 1 < N; ++k) {
    const Eigen::VectorXd ua = solution.u.col(k).head(n), ub = solution.u.col(k).segment(n, n);
    const double alpha = std::clamp(solution.u(relaxed.alpha_index(), k), 0.0, 1.0);
    const double a = solution.s[k], h = (solution.s[k + 1] - a) / pieces;
    for (int j = 0; j < pieces; ++j) {
      piece(a + (j + alpha) * h, ua);
      piece(j + 1 == pieces ? solution.s[k + 1] : a + (j + 1) * h, ub);
    }
  }
  law.knots.back() = 1.0;
  law.values.resize(n, static_cast<Eigen::Index>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i)
    law.values.col(static_cast<Eigen::Index>(i)) = values[i];
  law.validate();
  return law;
}

ChatteringCheck check_chattering(const RelaxedOcp& relaxed, const DirectSolution& solution,
                                 int pieces) {
  const Ocp& ocp = relaxed.original();
  const ControlLaw law = chattering_law(relaxed, solution, pieces);
  const int K = law.num_intervals();
  // Simpson's points on every piece; the control of the piece at all three.
  std::vector<double> s;
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < 3; ++j)
      s.push_back(law.knots[k] + 0.5 * j * (law.knots[k + 1] - law.knots[k]));
  IntegratorOptions opt;
  opt.rtol = 1e-10;
  CvodesIntegrator integrator(relaxed.original_ptr(), opt);
  const Trajectory tr = integrator.integrate(ocp.initial_state(), solution.tf, law, s);
  Eigen::MatrixXd uq(ocp.nu(), 3 * K);
  std::vector<double> w(3 * K);
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < 3; ++j) {
      uq.col(3 * k + j) = law.values.col(k);
      w[3 * k + j] = kSimpsonWeights[j] * (law.knots[k + 1] - law.knots[k]);
    }
  ChatteringCheck c;
  c.pieces = pieces;
  c.switches = K - 1;
  const int n = ocp.nu();
  for (Eigen::Index k = 0; k + 1 < solution.u.cols(); ++k) {
    const double alpha = solution.u(relaxed.alpha_index(), k);
    const Eigen::VectorXd ua = solution.u.col(k).head(n), ub = solution.u.col(k).segment(n, n);
    if (alpha > 0.01 && alpha < 0.99 &&
        (ua - ub).cwiseAbs().maxCoeff() > 1e-6 * std::max(1.0, ua.cwiseAbs().maxCoeff()))
      ++c.mixed_intervals;
  }
  c.cost = cost_split(ocp, solution.tf, tr.z, uq, w);
  c.final_mean = ocp.mean(tr.z.col(tr.z.cols() - 1).data());
  for (const auto& t : ocp.data().target)
    c.target_miss = std::max(c.target_miss, std::abs(c.final_mean(t.index) - t.value));
  return c;
}

}  // namespace statlin
