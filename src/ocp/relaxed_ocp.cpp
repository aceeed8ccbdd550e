#include "ocp/relaxed_ocp.hpp"

#include "core/errors.hpp"

namespace statlin {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::vector<std::string> suffixed(const std::vector<std::string>& names, const std::string& s) {
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back(n + s);
  return out;
}

template <class T>
std::vector<T> concatenated(std::vector<T> a, const std::vector<T>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

RelaxedOcp::RelaxedOcp(std::shared_ptr<const Ocp> original)
    : ocp_(std::move(original)), data_(ocp_->data()), n_(ocp_->nu()) {
  const ProblemData& d = ocp_->data();
  data_.name = d.name + " (relaxed)";
  data_.control_names =
      concatenated(suffixed(d.control_names, "_a"), suffixed(d.control_names, "_b"));
  data_.control_names.push_back("alpha");
  if (d.solver_control_form) {
    ControlForm& form = *data_.solver_control_form;
    form.control_names = concatenated(suffixed(d.solver_control_form->control_names, "_a"),
                                      suffixed(d.solver_control_form->control_names, "_b"));
    form.control_names.push_back("alpha");
    form.formula = "u_a and u_b each by " + d.solver_control_form->formula +
                   "; the dynamics alpha F(z, u_a) + (1 - alpha) F(z, u_b)";
  }
  data_.path_constraint_names = concatenated(suffixed(d.path_constraint_names, "_a"),
                                             suffixed(d.path_constraint_names, "_b"));
  data_.u_lower.resize(nu());
  data_.u_upper.resize(nu());
  data_.u_guess.resize(nu());
  data_.u_lower << d.u_lower, d.u_lower, 0.0;
  data_.u_upper << d.u_upper, d.u_upper, 1.0;
  if (d.control_periods.size() != 0) {
    data_.control_periods.resize(nu());
    data_.control_periods << d.control_periods, d.control_periods, 0.0;
  }
  data_.u_guess = lift(d.u_guess.data());
  data_.warm_start_frozen_controls.clear();
  for (int i : d.warm_start_frozen_controls) {
    data_.warm_start_frozen_controls.push_back(i);
    data_.warm_start_frozen_controls.push_back(n_ + i);
  }
  data_.strict_control_bounds = true;
  // Only the direct methods solve it: there is no maximum condition to declare.
  data_.control_maximisation = ControlMaximisation{};
}

VectorXd RelaxedOcp::lift(const double* u) const {
  VectorXd v(nu());
  const Eigen::Map<const VectorXd> w(u, n_);
  v << w, w, 0.5;
  return v;
}

void RelaxedOcp::rhs(const double* z, const double* u, double* dz) const {
  const int nz = ocp_->nz();
  const double alpha = u[alpha_index()];
  VectorXd Fb(nz);
  ocp_->rhs(z, u, dz);
  ocp_->rhs(z, u + n_, Fb.data());
  Eigen::Map<VectorXd> F(dz, nz);
  F = alpha * F + (1 - alpha) * Fb;
}

template <class Derivatives>
void RelaxedOcp::combine_rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                                         double* Fu, const Derivatives& derivatives) const {
  const int nz = ocp_->nz();
  const double alpha = u[alpha_index()];
  VectorXd Fa(nz), Fb(nz);
  MatrixXd Fza(nz, nz), Fzb(nz, nz), Fua(nz, n_), Fub(nz, n_);
  derivatives(z, u, Fa.data(), Fza.data(), Fua.data());
  derivatives(z, u + n_, Fb.data(), Fzb.data(), Fub.data());
  Eigen::Map<VectorXd>(dz, nz) = alpha * Fa + (1 - alpha) * Fb;
  Eigen::Map<MatrixXd>(Fz, nz, nz) = alpha * Fza + (1 - alpha) * Fzb;
  Eigen::Map<MatrixXd> FU(Fu, nz, nu());
  FU.leftCols(n_) = alpha * Fua;
  FU.middleCols(n_, n_) = (1 - alpha) * Fub;
  FU.col(alpha_index()) = Fa - Fb;
}

void RelaxedOcp::rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                                 double* Fu) const {
  combine_rhs_derivatives(z, u, dz, Fz, Fu,
                          [this](const double* zz, const double* uu, double* f, double* fz,
                                 double* fu) { ocp_->rhs_derivatives(zz, uu, f, fz, fu); });
}

void RelaxedOcp::rhs_derivatives_reference(const double* z, const double* u, double* dz, double* Fz,
                                           double* Fu) const {
  combine_rhs_derivatives(
      z, u, dz, Fz, Fu,
      [this](const double* zz, const double* uu, double* f, double* fz, double* fu) {
        ocp_->rhs_derivatives_reference(zz, uu, f, fz, fu);
      });
}

double RelaxedOcp::running_cost(const double* z, const double* u) const {
  const double alpha = u[alpha_index()];
  return alpha * ocp_->running_cost(z, u) + (1 - alpha) * ocp_->running_cost(z, u + n_);
}

void RelaxedOcp::running_cost_gradient(const double* z, const double* u, double* lz,
                                       double* lu) const {
  const int nz = ocp_->nz();
  const double alpha = u[alpha_index()];
  VectorXd lza(nz), lzb(nz), lua(n_), lub(n_);
  ocp_->running_cost_gradient(z, u, lza.data(), lua.data());
  ocp_->running_cost_gradient(z, u + n_, lzb.data(), lub.data());
  Eigen::Map<VectorXd>(lz, nz) = alpha * lza + (1 - alpha) * lzb;
  Eigen::Map<VectorXd> LU(lu, nu());
  LU.head(n_) = alpha * lua;
  LU.segment(n_, n_) = (1 - alpha) * lub;
  LU(alpha_index()) = ocp_->running_cost(z, u) - ocp_->running_cost(z, u + n_);
}

void RelaxedOcp::path_constraints(const double* z, const double* u, double* c) const {
  ocp_->path_constraints(z, u, c);
  ocp_->path_constraints(z, u + n_, c + ocp_->nc());
}

void RelaxedOcp::path_constraint_derivatives(const double* z, const double* u, double* c,
                                             double* cz, double* cu) const {
  const int nz = ocp_->nz(), nc = ocp_->nc();
  if (nc == 0) return;
  MatrixXd cza(nc, nz), czb(nc, nz), cua(nc, n_), cub(nc, n_);
  ocp_->path_constraint_derivatives(z, u, c, cza.data(), cua.data());
  ocp_->path_constraint_derivatives(z, u + n_, c + nc, czb.data(), cub.data());
  Eigen::Map<MatrixXd> CZ(cz, 2 * nc, nz), CU(cu, 2 * nc, nu());
  CZ.topRows(nc) = cza;
  CZ.bottomRows(nc) = czb;
  CU.setZero();
  CU.topLeftCorner(nc, n_) = cua;
  CU.block(nc, n_, nc, n_) = cub;
}

// L_R = alpha L(z, u_a; a, mu, rho_a) + (1 - alpha) L(z, u_b; a, mu, rho_b)
// with the constraint terms unweighted, where the original's node Lagrangian
// L = a l + mu.F + rho.c is linear in (a, mu, rho): so alpha's weight goes
// into a and mu, and the cross terms d^2 L_R / d alpha dw are the gradients
// of a l + mu.F at either control (with opposite signs).
template <class NodeHessian>
void RelaxedOcp::relaxed_hessian(const double* z, const double* u, double a, const double* mu,
                                 const double* rho, double* H,
                                 const NodeHessian& node_hessian) const {
  const int nz = ocp_->nz(), nc = ocp_->nc(), nw = nz + n_, NW = nz + nu();
  const double alpha = u[alpha_index()];
  const Eigen::Map<const VectorXd> m(mu, nz);
  Eigen::Map<MatrixXd> HR(H, NW, NW);
  HR.setZero();
  const VectorXd zero_rho = VectorXd::Zero(nc);
  for (int branch = 0; branch < 2; ++branch) {
    const double* ub = u + branch * n_;
    const double w = branch == 0 ? alpha : 1 - alpha;
    const double* rb = nc == 0 || rho == nullptr ? zero_rho.data() : rho + branch * nc;
    const VectorXd wmu = w * m;
    MatrixXd Hb(nw, nw);
    node_hessian(z, ub, w * a, wmu.data(), rb, Hb.data());
    // The original's w = (z, u) into (z, u_a, u_b, alpha).
    auto at = [&](int i) { return i < nz ? i : i + branch * n_; };
    for (int j = 0; j < nw; ++j)
      for (int i = 0; i < nw; ++i) HR(at(i), at(j)) += Hb(i, j);
    // d/d alpha of the branch's (a l + mu.F) gradient: +-(a grad l + [Fz Fu]^T mu).
    VectorXd F(nz), lz(nz), lu(n_);
    MatrixXd Fz(nz, nz), Fu(nz, n_);
    ocp_->rhs_derivatives(z, ub, F.data(), Fz.data(), Fu.data());
    ocp_->running_cost_gradient(z, ub, lz.data(), lu.data());
    VectorXd g(nw);
    g.head(nz) = a * lz + Fz.transpose() * m;
    g.tail(n_) = a * lu + Fu.transpose() * m;
    const double sign = branch == 0 ? 1.0 : -1.0;
    for (int i = 0; i < nw; ++i) {
      HR(at(i), nz + alpha_index()) += sign * g(i);
      HR(nz + alpha_index(), at(i)) += sign * g(i);
    }
  }
}

void RelaxedOcp::node_hessian(const double* z, const double* u, double a, const double* mu,
                              const double* rho, double* H) const {
  relaxed_hessian(
      z, u, a, mu, rho, H,
      [this](const double* zz, const double* uu, double aa, const double* mm, const double* rr,
             double* out) { ocp_->node_hessian(zz, uu, aa, mm, rr, out); });
}

void RelaxedOcp::node_hessian_reference(const double* z, const double* u, double a,
                                        const double* mu, const double* rho, double* H) const {
  relaxed_hessian(
      z, u, a, mu, rho, H,
      [this](const double* zz, const double* uu, double aa, const double* mm, const double* rr,
             double* out) { ocp_->node_hessian_reference(zz, uu, aa, mm, rr, out); });
}

Ocp::RunningTerms RelaxedOcp::running_terms(const double* z, const double* u) const {
  const double alpha = u[alpha_index()];
  const RunningTerms a = ocp_->running_terms(z, u), b = ocp_->running_terms(z, u + n_);
  return {alpha * a.L + (1 - alpha) * b.L, alpha * a.trQP + (1 - alpha) * b.trQP,
          alpha * a.R + (1 - alpha) * b.R};
}

void RelaxedOcp::export_control(const double* z, const double* u, double* out) const {
  ocp_->export_control(z, u, out);
  ocp_->export_control(z, u + n_, out + n_);
  out[alpha_index()] = u[alpha_index()];
}

void RelaxedOcp::import_control(const double* z, const double* u, double* out) const {
  ocp_->import_control(z, u, out);
  ocp_->import_control(z, u + n_, out + n_);
  out[alpha_index()] = u[alpha_index()];
}

void RelaxedOcp::sde_drift(const double* x, const double* u, double* dx) const {
  const int nx = ocp_->nx();
  const double alpha = u[alpha_index()];
  VectorXd b(nx);
  ocp_->sde_drift(x, u, dx);
  ocp_->sde_drift(x, u + n_, b.data());
  Eigen::Map<VectorXd> D(dx, nx);
  D = alpha * D + (1 - alpha) * b;
}

void RelaxedOcp::dispersion(const double* x, const double* u, double* G) const {
  const int size = ocp_->nx() * ocp_->nw_max();
  VectorXd Gb(size);
  ocp_->dispersion(x, u, G);
  ocp_->dispersion(x, u + n_, Gb.data());
  if ((Eigen::Map<const VectorXd>(G, size) - Gb).cwiseAbs().maxCoeff() != 0.0)
    throw SolverError(
        "relaxed control: the two controls have different dispersions, whose "
        "average G G^T this Monte Carlo cannot sample");
}

double RelaxedOcp::control_norm(const double* m, const double* u) const {
  const double alpha = u[alpha_index()];
  return alpha * ocp_->control_norm(m, u) + (1 - alpha) * ocp_->control_norm(m, u + n_);
}

double RelaxedOcp::applied_control_norm(const double* x, const double* u) const {
  const double alpha = u[alpha_index()];
  return alpha * ocp_->applied_control_norm(x, u) +
         (1 - alpha) * ocp_->applied_control_norm(x, u + n_);
}

}  // namespace statlin
