#pragma once
// OcpModel<System> implements the run-time Ocp interface for a MomentSystem
// or DeterministicSystem by evaluating the system's templates with doubles
// and with Jets (all fixed-size, on the stack).
#include <algorithm>
#include <array>
#include <memory>

#include "ad/jet.hpp"
#include "moments/moment_system.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

template <class System>
class OcpModel final : public Ocp {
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
    using J = ad::Jet<double, NZ + NU>;
    J zj[NZ], uj[NU], fj[NZ];
    ad::seed(z, NZ, 0, zj);
    ad::seed(u, NU, NZ, uj);
    system_.F(zj, uj, fj);
    for (int i = 0; i < NZ; ++i) {
      dz[i] = fj[i].a;
      for (int j = 0; j < NZ; ++j) Fz[i + j * NZ] = fj[i].v[j];
      for (int j = 0; j < NU; ++j) Fu[i + j * NZ] = fj[i].v[NZ + j];
    }
  }

  double running_cost(const double* z, const double* u) const override {
    return system_.running_cost(z, u);
  }
  double terminal_cost(const double* z) const override { return system_.terminal_cost(z); }

  void running_cost_gradient(const double* z, const double* u, double* lz,
                             double* lu) const override {
    using J = ad::Jet<double, NZ + NU>;
    J zj[NZ], uj[NU];
    ad::seed(z, NZ, 0, zj);
    ad::seed(u, NU, NZ, uj);
    const J l = system_.running_cost(zj, uj);
    for (int j = 0; j < NZ; ++j) lz[j] = l.v[j];
    for (int j = 0; j < NU; ++j) lu[j] = l.v[NZ + j];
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

  void sde_drift(const double* x, const double* u, double* dx) const override {
    system_.model.sde_drift(x, u, dx);
  }
  void dispersion(const double* x, const double* u, double* G) const override {
    system_.model.G(x, u, G);
  }
  double control_norm(const double* m, const double* u) const override {
    return system_.model.control_norm(m, u);
  }

 private:
  System system_;
};

// The OCP of a model: its statistical linearization, or the plain OCP of a
// deterministic model.
template <class Model>
std::shared_ptr<const Ocp> make_ocp(Model model) {
  if constexpr (Model::stochastic)
    return std::make_shared<OcpModel<MomentSystem<Model>>>(MomentSystem<Model>(std::move(model)));
  else
    return std::make_shared<OcpModel<DeterministicSystem<Model>>>(
        DeterministicSystem<Model>(std::move(model)));
}

}  // namespace statlin
