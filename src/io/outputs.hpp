#pragma once
// The output files of docs/file-formats.md, as strings (written atomically by the caller).
#include <nlohmann/json.hpp>
#include <string>

#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

// trajectory.csv: t, m_<state>..., P_<a>_<b>..., <control columns>..., u_norm.
std::string trajectory_csv(const Ocp& ocp, const Trajectory& trajectory);

// mc.json: samples, seed, threads, dt, steps, wall_s, final_mean, final_std,
// final_mean_ci, final_std_ci, max_rel_err_mean, max_rel_err_cov (+ SL finals).
nlohmann::json mc_json(const Ocp& ocp, const MonteCarloResult& mc, const MomentErrors& errors,
                       const Trajectory& sl);

// mc_errors.csv: t, rel_err_mean, rel_err_cov, then per state the MC and SL mean and std,
// then u_norm_min, u_norm_mean, u_norm_max (the realised control norm over all samples).
std::string mc_errors_csv(const Ocp& ocp, const MonteCarloResult& mc, const MomentErrors& errors);

// samples.csv: sample, t, <state names>..., u_norm; one row per recorded sample
// per snapshot, sample by sample (MonteCarloOptions::paths).
std::string samples_csv(const Ocp& ocp, const MonteCarloResult& mc);

// Arrays of doubles for JSON, with non-finite values as null.
nlohmann::json to_json_array(const Eigen::VectorXd& v);

}  // namespace statlin
