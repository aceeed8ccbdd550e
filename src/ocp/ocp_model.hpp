#pragma once
// OcpModel<System> implements the run-time Ocp interface for a MomentSystem
// or DeterministicSystem by evaluating the system's templates with doubles
// and with Jets (all fixed-size, on the stack).
#include <algorithm>
#include <array>
#include <memory>

#include "ad/hessian_jet.hpp"
#include "ad/jet.hpp"
#include "moments/moment_system.hpp"
#include "ocp/ocp.hpp"
#include "ocp/sde_lanes.hpp"

namespace statlin {

// SdeLanes for the OcpModel of a model with sde_lanes, nothing otherwise.
template <bool>
struct SdeLanesBase {};
template <>
struct SdeLanesBase<true> : SdeLanes {};

template <class System>
class OcpModel final : public Ocp,
                       public SdeLanesBase<hook::sde_lanes<typename System::ModelType>()> {
 public:
  static constexpr int NX = System::nx, NZ = System::nz, NU = System::nu, NC = System::nc;

  explicit OcpModel(System system) : system_(std::move(system)) {}

  const System& system() const { return system_; }
  const ProblemData& data() const override { return system_.model.data(); }
  int nx() const override { return NX; }
  int nz() const override { return NZ; }
  int nu() const override { return NU; }
  int nc() const override { return NC; }
  int nw_max() const override { return System::nw_max; }
  bool has_moments() const override { return System::has_moments; }

  void rhs(const double* z, const double* u, double* dz) const override { system_.F(z, u, dz); }

  void rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                       double* Fu) const override {
    if constexpr (System::has_moments)
      moment_rhs_derivatives(z, u, dz, Fz, Fu);
    else
      rhs_derivatives_reference(z, u, dz, Fz, Fu);
  }
  void rhs_derivatives_reference(const double* z, const double* u, double* dz, double* Fz,
                                 double* Fu) const override {
    First zj[NZ], uj[NU], fj[NZ];
    seed_first(z, u, zj, uj);
    system_.F(zj, uj, fj);
    split(fj, NZ, dz, Fz, Fu);
  }

  double running_cost(const double* z, const double* u) const override {
    return system_.running_cost(z, u);
  }
  double terminal_cost(const double* z) const override { return system_.terminal_cost(z); }

  void running_cost_gradient(const double* z, const double* u, double* lz,
                             double* lu) const override {
    First zj[NZ], uj[NU];
    seed_first(z, u, zj, uj);
    const First l = system_.running_cost(zj, uj);
    double value;
    split(&l, 1, &value, lz, lu);
  }

  void terminal_cost_gradient(const double* z, double* phi_z) const override {
    using J = ad::Jet<double, NZ>;
    J zj[NZ];
    ad::seed(z, NZ, 0, zj);
    const J phi = system_.terminal_cost(zj);
    for (int j = 0; j < NZ; ++j) phi_z[j] = phi.v[j];
  }

  void path_constraints(const double* z, const double* u, double* c) const override {
    if constexpr (NC > 0) system_.path_constraints(z, u, c);
  }

  void path_constraint_derivatives(const double* z, const double* u, double* c, double* cz,
                                   double* cu) const override {
    if constexpr (NC > 0) {
      First zj[NZ], uj[NU], cj[NC];
      seed_first(z, u, zj, uj);
      system_.path_constraints(zj, uj, cj);
      split(cj, NC, c, cz, cu);
    } else {
      (void)z, (void)u, (void)c, (void)cz, (void)cu;
    }
  }

  void node_hessian(const double* z, const double* u, double a, const double* mu, const double* rho,
                    double* H) const override {
    constexpr int N = NZ + NU;
    Eigen::Map<Eigen::Matrix<double, N, N>> Hm(H);
    if constexpr (System::has_moments) {
      moment_hessian(z, u, a, mu, Hm);
    } else {
      node_hessian_reference(z, u, a, mu, nullptr, H);
    }
    if constexpr (NC > 0) {
      if (rho != nullptr) Hm += constraint_hessian(z, u, rho);
    }
  }

  void control_hessian(const double* z, const double* u, double a, const double* mu,
                       const double* rho, double* Huu) const override {
    if constexpr (System::has_moments) {
      Eigen::Map<Eigen::Matrix<double, NU, NU>> Hm(Huu);
      moment_control_hessian(z, u, a, mu, Hm);
      if constexpr (NC > 0) {
        if (rho != nullptr)
          Hm += constraint_hessian(z, u, rho).template bottomRightCorner<NU, NU>();
      }
    } else {
      // Small and fixed-size: on the stack, as the ascent calls it at every Newton step.
      Eigen::Matrix<double, NZ + NU, NZ + NU> H;
      node_hessian(z, u, a, mu, rho, H.data());
      Eigen::Map<Eigen::Matrix<double, NU, NU>> out(Huu);
      out = H.template bottomRightCorner<NU, NU>();
    }
  }

  void node_hessian_reference(const double* z, const double* u, double a, const double* mu,
                              const double* rho, double* H) const override {
    constexpr int N = NZ + NU;
    using Inner = ad::Jet<double, N>;
    using Outer = ad::Jet<Inner, N>;
    Outer zj[NZ], uj[NU];
    ad::seed_twice(z, NZ, 0, zj);
    ad::seed_twice(u, NU, NZ, uj);
    Outer phi = node_lagrangian(zj, uj, a, mu);
    if constexpr (NC > 0) {
      // The constraints through the same nested Jet, not constraint_hessian's
      // HessianJet, so that the reference shares no second-order code with node_hessian.
      if (rho != nullptr) {
        Outer c[NC];
        system_.path_constraints(zj, uj, c);
        for (int k = 0; k < NC; ++k) phi += rho[k] * c[k];
      }
    }
    Eigen::Map<Eigen::Matrix<double, N, N>> Hm(H);
    for (int r = 0; r < N; ++r)
      for (int col = 0; col < N; ++col) Hm(r, col) = phi.v[r].v[col];
  }

  void terminal_cost_hessian(const double* z, double* H) const override {
    using Inner = ad::Jet<double, NZ>;
    using Outer = ad::Jet<Inner, NZ>;
    Outer zj[NZ];
    ad::seed_twice(z, NZ, 0, zj);
    const Outer phi = system_.terminal_cost(zj);
    for (int r = 0; r < NZ; ++r)
      for (int col = 0; col < NZ; ++col) H[r + col * NZ] = phi.v[r].v[col];
  }

  RunningTerms running_terms(const double* z, const double* u) const override {
    RunningTerms t;
    t.L = hook::running_cost(system_.model, z, u);
    t.R = hook::regularization(system_.model, u);
    t.trQP = system_.running_cost(z, u) - t.L - t.R;
    return t;
  }
  TerminalTerms terminal_terms(const double* z) const override {
    TerminalTerms t;
    t.psi = hook::terminal_cost(system_.model, z);
    t.trQfP = system_.terminal_cost(z) - t.psi;
    return t;
  }

  void sde_drift(const double* x, const double* u, double* dx) const override {
    hook::sde_drift(system_.model, x, u, dx);
  }
  void dispersion(const double* x, const double* u, double* G) const override {
    hook::dispersion(system_.model, x, u, G);
  }
  double control_norm(const double* m, const double* u) const override {
    return hook::control_norm(system_.model, m, u);
  }
  double applied_control_norm(const double* x, const double* u) const override {
    return hook::applied_control_norm(system_.model, x, u);
  }
  // SdeLanes (sde_lanes models only; for the others these are unused and
  // override nothing, hence no `override`).
  void sde_drift_lanes(const lanes::Pack* x, const lanes::Pack* u, lanes::Pack* dx) const {
    hook::sde_drift(system_.model, x, u, dx);
  }
  void dispersion_lanes(const lanes::Pack* x, const lanes::Pack* u, lanes::Pack* G) const {
    hook::dispersion(system_.model, x, u, G);
  }
  void euler_maruyama_lanes(lanes::Pack* x, const double* u, int steps, int nw, double dt,
                            const lanes::Pack* dW) const {
    // nw as a constant where it usually is (one Brownian column, or all of
    // them), so that the unused columns of G are never formed.
    if (nw == 1)
      lanes_steps<1>(x, u, steps, nw, dt, dW);
    else if (nw == System::nw_max)
      lanes_steps<System::nw_max>(x, u, steps, nw, dt, dW);
    else
      lanes_steps<0>(x, u, steps, nw, dt, dW);
  }
  void export_control(const double* z, const double* u, double* out) const override {
    hook::export_control(system_.model, z, u, out);
  }
  void import_control(const double* z, const double* u, double* out) const override {
    hook::import_control(system_.model, z, u, out);
  }

 private:
  // First derivatives in all of (z, u): z in directions 0..NZ-1, u after them.
  using First = ad::Jet<double, NZ + NU>;
  static void seed_first(const double* z, const double* u, First* zj, First* uj) {
    ad::seed(z, NZ, 0, zj);
    ad::seed(u, NU, NZ, uj);
  }
  // Values y (m) and the column-major Jacobians y_z (m x NZ), y_u (m x NU).
  static void split(const First* y, int m, double* value, double* y_z, double* y_u) {
    for (int i = 0; i < m; ++i) {
      value[i] = y[i].a;
      for (int j = 0; j < NZ; ++j) y_z[i + j * m] = y[i].v[j];
      for (int j = 0; j < NU; ++j) y_u[i + j * m] = y[i].v[NZ + j];
    }
  }

  // f (fj[i].a) and A (fj[i].v[k]) at (m, u) = (z[0..NX), u), each with its
  // gradient over w = (m, u): the one AD evaluation F's Jacobian and the
  // Hessian's w-P block need.
  void f_and_A_over_w(const double* z, const double* u,
                      ad::Jet<ad::Jet<double, NX + NU>, NX>* fj) const {
    using W1 = ad::Jet<double, NX + NU>;
    using JA = ad::Jet<W1, NX>;
    JA mj[NX], uj[NU];
    for (int i = 0; i < NX; ++i) {
      mj[i] = JA(W1(z[i]));
      mj[i].a.v[i] = 1.0;
      mj[i].v[i] = W1(1.0);
    }
    for (int i = 0; i < NU; ++i) {
      uj[i] = JA(W1(u[i]));
      uj[i].a.v[NX + i] = 1.0;
    }
    linearized_f(system_.model, mj, uj, fj);
  }

  // F's Jacobians for a moment system, using that F is affine in P:
  //   d m'/dw = D_w f,  d m'/dP = 0,
  //   d P'/dw_r = (D_r A) P + P (D_r A)^T + D_r(G G^T),
  //   d P'/dP_e = A E_e + E_e A^T,  E_e = e_k e_l^T + e_l e_k^T (e_k e_k^T on the diagonal),
  // w = (m, u). Only D_w of (f, A, G) needs AD, a Jet over w instead of over
  // all of (z, u): a third of the work of the reference (bench_moments).
  void moment_rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                              double* Fu) const {
    constexpr int NW = NX + NU;
    constexpr int NG = System::nw_max;
    using W1 = ad::Jet<double, NW>;
    using JA = ad::Jet<W1, NX>;
    const auto& model = system_.model;
    system_.F(z, u, dz);  // the values exactly as rhs computes them
    JA fj[NX];
    f_and_A_over_w(z, u, fj);
    W1 w[NW], g[NX * NG];
    for (int r = 0; r < NW; ++r) {
      w[r] = W1(r < NX ? z[r] : u[r - NX]);
      w[r].v[r] = 1.0;
    }
    hook::dispersion(model, w, w + NX, g);
    double P[NX * NX], A[NX * NX];
    unpack_symmetric(z + NX, NX, P);
    for (int i = 0; i < NX; ++i)
      for (int j = 0; j < NX; ++j) A[i * NX + j] = fj[i].v[j].a;
    // Column r of the Jacobian over w: z columns for r < NX, u columns after.
    auto w_column = [&](int r) { return r < NX ? Fz + r * NZ : Fu + (r - NX) * NZ; };
    for (int r = 0; r < NW; ++r) {
      double* col = w_column(r);
      for (int i = 0; i < NX; ++i) col[i] = fj[i].a.v[r];
      // (D_r A) P, then its symmetric part plus D_r(G G^T), packed.
      double DAP[NX * NX];
      for (int i = 0; i < NX; ++i)
        for (int j = 0; j < NX; ++j) {
          double acc = 0.0;
          for (int k = 0; k < NX; ++k) acc += fj[i].v[k].v[r] * P[k * NX + j];
          DAP[i * NX + j] = acc;
        }
      for (int i = 0; i < NX; ++i)
        for (int j = i; j < NX; ++j) {
          double acc = DAP[i * NX + j] + DAP[j * NX + i];
          for (int q = 0; q < NG; ++q)
            acc += g[i * NG + q].v[r] * g[j * NG + q].a + g[i * NG + q].a * g[j * NG + q].v[r];
          col[NX + packed_index(i, j, NX)] = acc;
        }
    }
    for (int k = 0; k < NX; ++k)
      for (int l = k; l < NX; ++l) {
        double* col = Fz + (NX + packed_index(k, l, NX)) * NZ;
        for (int i = 0; i < NX; ++i) col[i] = 0.0;
        // (A E_e)_ij = A_ik [j = l] + A_il [j = k] (the second term off the diagonal only).
        auto AE = [&](int i, int j) {
          double v = j == l ? A[i * NX + k] : 0.0;
          if (k != l && j == k) v += A[i * NX + l];
          return v;
        };
        for (int i = 0; i < NX; ++i)
          for (int j = i; j < NX; ++j) col[NX + packed_index(i, j, NX)] = AE(i, j) + AE(j, i);
      }
  }

  // The node Lagrangian of a moment system, written with the symmetric matrix S
  // of the covariance multipliers (S_ii = mu_P,ii, S_ij = mu_P,ij / 2) so that
  // sum_{i<=j} mu_P,ij (A P + P A^T + G G^T)_ij = 2 sum_ik A_ik (S P)_ik + tr(S G G^T):
  //   phi = mu_m . f(w) + 2 sum_ik (S P)_ik A_ik(w) + tr(S G G^T(w)) + a (L(w) + R(u)) + a tr(Q P),
  // w = (m, u). phi is linear in P, so the P-P block is zero, the w-P block needs
  // only D_w A (second derivatives of f), and the w-w block third derivatives of f
  // with P held constant. Equal to the reference to rounding (tests/unit/test_node_hessian.cpp).
  template <class Map>
  void moment_hessian(const double* z, const double* u, double a, const double* mu, Map& Hm) const {
    constexpr int NW = NX + NU;
    double S[NX * NX], C[NX * NX];
    covariance_multipliers(z, mu, S, C);
    auto w_index = [](int r) { return r < NX ? r : NZ + (r - NX); };
    Hm.setZero();

    // w-w block: a Hessian Jet over w, with one more level over m for A.
    {
      using W2 = ad::HessianJet<NW>;
      W2 w[NW];
      for (int r = 0; r < NW; ++r) w[r] = W2::variable(r < NX ? z[r] : u[r - NX], r);
      const W2 phi = lagrangian_over_w(w, a, mu, S, C);
      for (int r = 0; r < NW; ++r)
        for (int c = 0; c < NW; ++c) Hm(w_index(r), w_index(c)) = phi.hessian(r, c);
    }

    // w-P block: d/dw of dphi/dp_e = 2 sum_i (A_ij S_ik + [k != j] A_ik S_ij), e = (k, j), k <= j.
    {
      ad::Jet<ad::Jet<double, NW>, NX> fj[NX];
      f_and_A_over_w(z, u, fj);
      // dA[i][k] = D_w A_ik.
      for (int k = 0; k < NX; ++k)
        for (int j = k; j < NX; ++j) {
          const int e = NX + packed_index(k, j, NX);
          for (int r = 0; r < NW; ++r) {
            double v = 0.0;
            for (int i = 0; i < NX; ++i) {
              v += fj[i].v[j].v[r] * S[i * NX + k];
              if (k != j) v += fj[i].v[k].v[r] * S[i * NX + j];
            }
            Hm(w_index(r), e) = Hm(e, w_index(r)) = 2.0 * v;
          }
        }
    }
  }

  // S (the covariance multipliers as a symmetric matrix) and C = S P.
  void covariance_multipliers(const double* z, const double* mu, double* S, double* C) const {
    double P[NX * NX];
    unpack_symmetric(z + NX, NX, P);
    for (int i = 0; i < NX; ++i)
      for (int j = 0; j < NX; ++j) {
        const double m = mu[NX + packed_index(std::min(i, j), std::max(i, j), NX)];
        S[i * NX + j] = i == j ? m : 0.5 * m;
      }
    for (int i = 0; i < NX; ++i)
      for (int k = 0; k < NX; ++k) {
        double c = 0.0;
        for (int l = 0; l < NX; ++l) c += S[i * NX + l] * P[l * NX + k];
        C[i * NX + k] = c;
      }
  }

  // The part of phi that depends on w = (m, u), in a Hessian Jet W2 whose
  // variables the caller has seeded, with one more Jet level over m for A.
  template <class W2>
  W2 lagrangian_over_w(const W2* w, double a, const double* mu, const double* S,
                       const double* C) const {
    const auto& model = system_.model;
    using JA = ad::Jet<W2, NX>;
    JA mj[NX], uj[NU], fj[NX];
    for (int i = 0; i < NX; ++i) {
      mj[i] = JA(w[i]);
      mj[i].v[i] = W2(1.0);
    }
    for (int i = 0; i < NU; ++i) uj[i] = JA(w[NX + i]);
    linearized_f(model, mj, uj, fj);
    W2 g[NX * System::nw_max];
    hook::dispersion(model, w, w + NX, g);
    W2 phi = a * (hook::running_cost(model, w, w + NX) + hook::regularization(model, w + NX));
    for (int i = 0; i < NX; ++i) {
      if (mu[i] != 0.0) phi += mu[i] * fj[i].a;
      for (int k = 0; k < NX; ++k)
        if (C[i * NX + k] != 0.0) phi += (2.0 * C[i * NX + k]) * fj[i].v[k];
    }
    for (int i = 0; i < NX; ++i)
      for (int j = 0; j < NX; ++j) {
        if (S[i * NX + j] == 0.0) continue;
        W2 gg = g[i * System::nw_max] * g[j * System::nw_max];
        for (int q = 1; q < System::nw_max; ++q)
          gg += g[i * System::nw_max + q] * g[j * System::nw_max + q];
        phi += S[i * NX + j] * gg;
      }
    return phi;
  }

  // The u-u block of moment_hessian's w-w block: the same Lagrangian with m
  // held constant, so the Hessian Jet runs over u alone (10 of Problem 7's 15
  // variables: 55 second derivatives instead of 120) and the w-P block is not
  // needed at all.
  template <class Map>
  void moment_control_hessian(const double* z, const double* u, double a, const double* mu,
                              Map& Hm) const {
    double S[NX * NX], C[NX * NX];
    covariance_multipliers(z, mu, S, C);
    using U2 = ad::HessianJet<NU>;
    U2 w[NX + NU];
    for (int i = 0; i < NX; ++i) w[i] = U2(z[i]);
    for (int r = 0; r < NU; ++r) w[NX + r] = U2::variable(u[r], r);
    const U2 phi = lagrangian_over_w(w, a, mu, S, C);
    for (int r = 0; r < NU; ++r)
      for (int c = 0; c < NU; ++c) Hm(r, c) = phi.hessian(r, c);
  }

  template <class T>
  T node_lagrangian(const T* z, const T* u, double a, const double* mu) const {
    T F[NZ];
    system_.F(z, u, F);
    T phi = a * system_.running_cost(z, u);
    for (int i = 0; i < NZ; ++i)
      if (mu[i] != 0.0) phi += mu[i] * F[i];
    return phi;
  }

  // Path constraints are cheap (no A inside): one second-order Jet over all of (z, u).
  Eigen::Matrix<double, NZ + NU, NZ + NU> constraint_hessian(const double* z, const double* u,
                                                             const double* rho) const {
    constexpr int N = NZ + NU;
    using HJ = ad::HessianJet<N>;
    HJ zj[NZ], uj[NU], c[std::max(NC, 1)];
    for (int i = 0; i < NZ; ++i) zj[i] = HJ::variable(z[i], i);
    for (int i = 0; i < NU; ++i) uj[i] = HJ::variable(u[i], NZ + i);
    system_.path_constraints(zj, uj, c);
    Eigen::Matrix<double, N, N> H = Eigen::Matrix<double, N, N>::Zero();
    for (int k = 0; k < NC; ++k)
      for (int r = 0; r < N; ++r)
        for (int col = 0; col < N; ++col) H(r, col) += rho[k] * c[k].hessian(r, col);
    return H;
  }

  // The loop of euler_maruyama_lanes, inlined: NWC columns of G, or nw when NWC is 0.
  template <int NWC>
  void lanes_steps(lanes::Pack* xp, const double* u, int steps, int nw, double dt,
                   const lanes::Pack* dW) const {
    constexpr int NG = System::nw_max;
    const int cols = NWC > 0 ? NWC : std::min(nw, NG);  // nw <= nw_max (validate_problem_data)
    const auto& model = system_.model;
    lanes::Pack x[NX], ul[NU], b[NX], G[NX * NG];
    for (int i = 0; i < NX; ++i) x[i] = xp[i];
    for (int step = 0; step < steps; ++step, u += NU, dW += cols) {
      for (int i = 0; i < NU; ++i) ul[i] = lanes::Pack(u[i]);
      hook::sde_drift(model, x, ul, b);
      hook::dispersion(model, x, ul, G);
      for (int r = 0; r < NX; ++r) {
        lanes::Pack noise(0.0);
        for (int w = 0; w < cols; ++w) noise += G[r * NG + w] * dW[w];
        x[r] += b[r] * dt + noise;
      }
    }
    for (int i = 0; i < NX; ++i) xp[i] = x[i];
  }

  System system_;
};

// The OCP of a model (model/model_hooks.hpp): its statistical linearization,
// or the plain OCP of a deterministic model. Throws InputError when the
// model's data() does not fit it (validate_problem_data).
template <class Model>
std::shared_ptr<const Ocp> make_ocp(Model model) {
  if constexpr (check_model<Model>()) {
    std::shared_ptr<const Ocp> ocp;
    if constexpr (Model::stochastic)
      ocp = std::make_shared<OcpModel<MomentSystem<Model>>>(MomentSystem<Model>(std::move(model)));
    else
      ocp = std::make_shared<OcpModel<DeterministicSystem<Model>>>(
          DeterministicSystem<Model>(std::move(model)));
    validate_problem_data(*ocp);
    return ocp;
  } else {
    return nullptr;
  }
}

}  // namespace statlin
