#pragma once
// The true SDE of an Ocp (ocp/ocp.hpp: sde_drift, dispersion) for
// lanes::kWidth samples at once, what Monte Carlo integrates.
//
// An OcpModel of a model with sde_lanes (model/model_hooks.hpp) implements
// SdeLanes by evaluating the model's templates with lanes::Pack; the free
// functions below use it when the OCP has it and otherwise send each lane
// through the OCP's double functions. Either way a lane's result depends on
// that lane's inputs only.
//
// Packs: x, dx nx of them; u nu; G nx * nw_max (row-major, as Ocp::dispersion).
#include <vector>

#include "core/lanes.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

class SdeLanes {
 public:
  virtual ~SdeLanes() = default;
  virtual void sde_drift_lanes(const lanes::Pack* x, const lanes::Pack* u,
                               lanes::Pack* dx) const = 0;
  virtual void dispersion_lanes(const lanes::Pack* x, const lanes::Pack* u,
                                lanes::Pack* G) const = 0;
  // See euler_maruyama_lanes below.
  virtual void euler_maruyama_lanes(lanes::Pack* x, const double* u, int steps, int nw, double dt,
                                    const lanes::Pack* dW) const = 0;
};

// The OCP's own lane functions, or null when it has none.
inline const SdeLanes* own_sde_lanes(const Ocp& ocp) {
  return dynamic_cast<const SdeLanes*>(&ocp);
}

inline void sde_drift_lanes(const Ocp& ocp, const lanes::Pack* x, const lanes::Pack* u,
                            lanes::Pack* dx) {
  if (const SdeLanes* own = own_sde_lanes(ocp)) return own->sde_drift_lanes(x, u, dx);
  const int n = ocp.nx(), m = ocp.nu();
  std::vector<double> xl(n), ul(m), bl(n);
  for (int l = 0; l < lanes::kWidth; ++l) {
    for (int i = 0; i < n; ++i) xl[i] = x[i][l];
    for (int i = 0; i < m; ++i) ul[i] = u[i][l];
    ocp.sde_drift(xl.data(), ul.data(), bl.data());
    for (int i = 0; i < n; ++i) dx[i].set(l, bl[i]);
  }
}

inline void dispersion_lanes(const Ocp& ocp, const lanes::Pack* x, const lanes::Pack* u,
                             lanes::Pack* G) {
  if (const SdeLanes* own = own_sde_lanes(ocp)) return own->dispersion_lanes(x, u, G);
  const int n = ocp.nx(), m = ocp.nu(), size = ocp.nx() * ocp.nw_max();
  std::vector<double> xl(n), ul(m), Gl(size);
  for (int l = 0; l < lanes::kWidth; ++l) {
    for (int i = 0; i < n; ++i) xl[i] = x[i][l];
    for (int i = 0; i < m; ++i) ul[i] = u[i][l];
    ocp.dispersion(xl.data(), ul.data(), Gl.data());
    for (int i = 0; i < size; ++i) G[i].set(l, Gl[i]);
  }
}

// `steps` Euler–Maruyama steps of dt from x (overwritten) for samples that
// share the control: u is nu x steps (column-major, the exported control of
// each step), dW nw x steps (the increments of G's leading nw columns). Per
// lane and step, exactly
//   x_r += b_r dt + (0 + G_r0 dW_0 + ... + G_r,nw-1 dW_nw-1)
// with b, G the drift and dispersion above.
inline void euler_maruyama_lanes(const Ocp& ocp, lanes::Pack* x, const double* u, int steps, int nw,
                                 double dt, const lanes::Pack* dW) {
  if (const SdeLanes* own = own_sde_lanes(ocp))
    return own->euler_maruyama_lanes(x, u, steps, nw, dt, dW);
  const int n = ocp.nx(), m = ocp.nu(), nw_max = ocp.nw_max();
  std::vector<double> xl(n), b(n), G(static_cast<std::size_t>(n) * nw_max);
  for (int l = 0; l < lanes::kWidth; ++l) {
    for (int i = 0; i < n; ++i) xl[i] = x[i][l];
    const double* us = u;
    const lanes::Pack* dw = dW;
    for (int step = 0; step < steps; ++step, us += m, dw += nw) {
      ocp.sde_drift(xl.data(), us, b.data());
      ocp.dispersion(xl.data(), us, G.data());
      for (int r = 0; r < n; ++r) {
        double noise = 0.0;
        for (int w = 0; w < nw; ++w) noise += G[r * nw_max + w] * dw[w][l];
        xl[r] += b[r] * dt + noise;
      }
    }
    for (int i = 0; i < n; ++i) x[i].set(l, xl[i]);
  }
}

}  // namespace statlin
