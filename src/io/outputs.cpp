#include "io/outputs.hpp"

#include <cmath>

#include "io/csv.hpp"

namespace statlin {

nlohmann::json to_json_array(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) {
    if (std::isfinite(v(i)))
      a.push_back(v(i));
    else
      a.push_back(nullptr);
  }
  return a;
}

std::string trajectory_csv(const Ocp& ocp, const Trajectory& trajectory) {
  std::vector<std::string> header{"t"};
  for (auto& c : ocp.state_column_names()) header.push_back(c);
  for (auto& c : ocp.control_column_names()) header.push_back(c);
  header.push_back("u_norm");
  std::vector<std::vector<double>> rows;
  const auto t = trajectory.t();
  for (int k = 0; k < trajectory.z.cols(); ++k) {
    std::vector<double> row{t[k]};
    for (int i = 0; i < trajectory.z.rows(); ++i) row.push_back(trajectory.z(i, k));
    for (int i = 0; i < trajectory.u.rows(); ++i) row.push_back(trajectory.u(i, k));
    row.push_back(ocp.control_norm(trajectory.z.col(k).data(), trajectory.u.col(k).data()));
    rows.push_back(std::move(row));
  }
  return format_csv(header, rows);
}

nlohmann::json mc_json(const Ocp& ocp, const MonteCarloResult& mc, const MomentErrors& errors,
                       const Trajectory& sl) {
  nlohmann::json j;
  j["problem"] = ocp.data().name;
  j["states"] = ocp.data().state_names;
  j["samples"] = mc.options.samples;
  j["seed"] = mc.options.seed;
  j["threads"] = mc.options.threads;
  j["ranks"] = mc.options.group.size;
  j["dt"] = mc.dt;
  j["steps"] = mc.options.steps;
  j["tf"] = mc.tf;
  j["wall_s"] = mc.wall_s;
  j["final_mean"] = to_json_array(mc.final_mean);
  j["final_std"] = to_json_array(mc.final_std);
  j["final_mean_ci"] = to_json_array(mc.final_mean_ci);
  j["final_std_ci"] = to_json_array(mc.final_std_ci);
  j["confidence"] = 0.95;
  const double* zf = sl.z.col(sl.z.cols() - 1).data();
  j["sl_final_mean"] = to_json_array(ocp.mean(zf));
  j["sl_final_std"] = to_json_array(ocp.covariance(zf).diagonal().cwiseMax(0.0).cwiseSqrt());
  j["max_rel_err_mean"] = errors.max_rel_err_mean;
  j["max_rel_err_cov"] = errors.max_rel_err_cov;
  j["max_err_mean_over_std"] = errors.max_err_mean_over_std;
  j["paths"] = mc.options.paths;
  j["scheme"] = "Euler-Maruyama (exact saturation for feedback laws)";
  return j;
}

std::string mc_errors_csv(const Ocp& ocp, const MonteCarloResult& mc, const MomentErrors& errors) {
  const auto& names = ocp.data().state_names;
  std::vector<std::string> header{"t", "rel_err_mean", "rel_err_cov"};
  for (const auto& s : names) {
    header.push_back("mc_mean_" + s);
    header.push_back("sl_mean_" + s);
    header.push_back("mc_std_" + s);
    header.push_back("sl_std_" + s);
  }
  for (const char* c : {"u_norm_min", "u_norm_mean", "u_norm_max"}) header.push_back(c);
  std::vector<std::vector<double>> rows;
  for (std::size_t k = 0; k < errors.t.size(); ++k) {
    std::vector<double> row{errors.t[k], errors.rel_err_mean[k], errors.rel_err_cov[k]};
    for (std::size_t i = 0; i < names.size(); ++i) {
      row.push_back(mc.mean(i, k));
      row.push_back(errors.sl_mean(i, k));
      row.push_back(std::sqrt(std::max(0.0, mc.cov[k](i, i))));
      row.push_back(errors.sl_std(i, k));
    }
    row.push_back(mc.control_norm_min(k));
    row.push_back(mc.control_norm_mean(k));
    row.push_back(mc.control_norm_max(k));
    rows.push_back(std::move(row));
  }
  return format_csv(header, rows);
}

std::string samples_csv(const Ocp& ocp, const MonteCarloResult& mc) {
  std::vector<std::string> header{"sample", "t"};
  for (const auto& s : ocp.data().state_names) header.push_back(s);
  header.push_back("u_norm");
  std::vector<std::vector<double>> rows;
  const int M = static_cast<int>(mc.t.size());
  rows.reserve(mc.path_states.size() * M);
  for (std::size_t i = 0; i < mc.path_states.size(); ++i) {
    const Eigen::MatrixXd& x = mc.path_states[i];
    for (int k = 0; k < M; ++k) {
      std::vector<double> row{static_cast<double>(i), mc.t[k]};
      for (int r = 0; r < x.rows(); ++r) row.push_back(x(r, k));
      row.push_back(mc.path_control_norm(static_cast<Eigen::Index>(i), k));
      rows.push_back(std::move(row));
    }
  }
  return format_csv(header, rows);
}

}  // namespace statlin
