#pragma once
// The statistical linearization (paper eq. syslin) of any model, as a generic
// OCP on the flat state z = (m, upper triangle of P):
//   m' = f(m, u),   P' = A P + P A^T + G G^T,   A = D_x f(m, u) by AD,
//   l(z, u) = L(m, u) + tr(Q P) + R(u),   Phi(z) = psi(m) + tr(Qf P).
// The templates work for any scalar T, so the derivatives of F (which contain
// second derivatives of f) come from evaluating F itself with Jets.
#include <type_traits>

#include "ad/jet.hpp"
#include "model/model_hooks.hpp"
#include "moments/packing.hpp"

namespace statlin {

// A model may linearise its law about a reference, `f_about(x, xref, u, dx)`
// (a feedback on x - m, see problems/powered_descent_feedback.hpp): A = D_x f
// is then formed with xref = m held constant.
// f at the Jet-seeded mean mj (inner level: the A seed), so that fj[i].a = f_i(m)
// and fj[i].v[j] = A_ij; the outer levels of mj, uj carry the caller's derivatives.
template <class Model, class J>
void linearized_f(const Model& model, const J* mj, const J* uj, J* fj) {
  if constexpr (hook::has_f_about<Model>) {
    J mref[Model::nx];
    for (int i = 0; i < Model::nx; ++i) mref[i] = J(mj[i].a);
    model.f_about(mj, mref, uj, fj);
  } else {
    model.f(mj, uj, fj);
  }
}

template <class Model>
struct MomentSystem {
  static constexpr int nx = Model::nx;
  static constexpr int nu = Model::nu;
  static constexpr int nz = nx + packed_size(nx);
  static constexpr int nc = model_nc<Model>();
  static constexpr int nw_max = model_nw_max<Model>();
  static constexpr bool has_moments = true;

  using ModelType = Model;
  Model model;

  explicit MomentSystem(Model m) : model(std::move(m)) {}

  template <class T>
  void F(const T* z, const T* u, T* dz) const {
    using J = ad::Jet<T, nx>;
    const T* m = z;
    J mj[nx], uj[nu], fj[nx];
    ad::seed(m, nx, 0, mj);
    ad::constant(u, nu, uj);
    linearized_f(model, mj, uj, fj);

    T A[nx * nx];
    for (int i = 0; i < nx; ++i) {
      dz[i] = fj[i].a;
      for (int j = 0; j < nx; ++j) A[i * nx + j] = fj[i].v[j];
    }
    T g[nx * nw_max];
    hook::dispersion(model, m, u, g);
    T P[nx * nx];
    unpack_symmetric(z + nx, nx, P);

    T AP[nx * nx];
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j) {
        T s = A[i * nx] * P[j];
        for (int k = 1; k < nx; ++k) s += A[i * nx + k] * P[k * nx + j];
        AP[i * nx + j] = s;
      }
    T* dP = dz + nx;
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) {
        T s = AP[i * nx + j] + AP[j * nx + i];
        for (int w = 0; w < nw_max; ++w) s += g[i * nw_max + w] * g[j * nw_max + w];
        dP[packed_index(i, j, nx)] = s;
      }
  }

  template <class T>
  T running_cost(const T* z, const T* u) const {
    return hook::running_cost(model, z, u) + hook::regularization(model, u) +
           trace_product(model.data().Q, z);
  }

  template <class T>
  T terminal_cost(const T* z) const {
    return hook::terminal_cost(model, z) + trace_product(model.data().Qf, z);
  }

  template <class T>
  void path_constraints(const T* z, const T* u, T* c) const {
    T P[nx * nx];
    unpack_symmetric(z + nx, nx, P);
    model.path_constraints(z, P, u, c);
  }

  // tr(W P) for a symmetric weight W: off-diagonal entries of the packed P count twice.
  template <class T, class Matrix>
  static T trace_product(const Matrix& W, const T* z) {
    T s = T(0.0);
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) {
        const double w = i == j ? W(i, i) : W(i, j) + W(j, i);
        if (w != 0.0) s += w * z[nx + packed_index(i, j, nx)];
      }
    return s;
  }
};

// A deterministic model as a plain OCP on z = x (no moments).
template <class Model>
struct DeterministicSystem {
  static constexpr int nx = Model::nx;
  static constexpr int nu = Model::nu;
  static constexpr int nz = nx;
  static constexpr int nc = model_nc<Model>();
  static constexpr int nw_max = model_nw_max<Model>();
  static constexpr bool has_moments = false;

  using ModelType = Model;
  Model model;

  explicit DeterministicSystem(Model m) : model(std::move(m)) {}

  template <class T>
  void F(const T* z, const T* u, T* dz) const {
    model.f(z, u, dz);
  }
  template <class T>
  T running_cost(const T* z, const T* u) const {
    return hook::running_cost(model, z, u) + hook::regularization(model, u);
  }
  template <class T>
  T terminal_cost(const T* z) const {
    return hook::terminal_cost(model, z);
  }
  template <class T>
  void path_constraints(const T* z, const T* u, T* c) const {
    T P[nx * nx];
    for (auto& p : P) p = T(0.0);
    model.path_constraints(z, P, u, c);
  }
};

}  // namespace statlin
