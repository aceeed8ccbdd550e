#include "problems/powered_descent.hpp"

#include "core/errors.hpp"
#include "model/config_matrices.hpp"

namespace statlin::powered_descent {

Parameters read_parameters(const Config& config, ProblemData& data) {
  Parameters p;
  p.T = positive_from_config(config, "T");
  p.umin = positive_from_config(config, "umin", /*allow_zero=*/true);
  p.umax = positive_from_config(config, "umax");
  if (p.umin >= p.umax) throw InputError("config keys 'umin', 'umax': umin must be below umax");
  p.q = positive_from_config(config, "q", true);
  p.g0 = positive_from_config(config, "g0", true);
  const Eigen::VectorXd sigma = vector_from_config(config, "sigma", nx);
  for (int i = 0; i < nx; ++i) p.sigma[i] = sigma(i);
  p.sigma_scale = positive_from_config(config, "sigma_scale", true);
  const std::string disp = config.string("dispersion");
  if (disp == "column")
    p.dispersion = Dispersion::column;
  else if (disp == "diagonal")
    p.dispersion = Dispersion::diagonal;
  else
    throw InputError("config key 'dispersion' must be \"column\" or \"diagonal\", got \"" + disp +
                     "\"");

  data.state_names = {"y", "z", "vy", "vz", "mu"};
  const Eigen::VectorXd r0 = vector_from_config(config, "r0", 2);
  const Eigen::VectorXd v0 = vector_from_config(config, "v0", 2);
  // Read before the comma initializer: an exception thrown inside it aborts in
  // Eigen's CommaInitializer destructor ("Too few coefficients").
  const double mu0 = positive_from_config(config, "mu0");
  data.m0.resize(nx);
  data.m0 << r0(0), r0(1), v0(0), v0(1), mu0;
  // P0_scale (continuable) scales the whole initial covariance: with it the
  // SL approximation error, driven by the mass variance, can be swept.
  data.P0 = covariance_from_config(config, "P0", nx) *
            (config.has("P0_scale") ? positive_from_config(config, "P0_scale") : 1.0);
  const double q_scale = positive_from_config(config, "Q_scale", true);
  data.Q = diagonal_weight_from_config(config, "Q", nx, q_scale);
  data.Qf = diagonal_weight_from_config(config, "Qf", nx, q_scale);
  data.target = {{0, 0.0}, {1, 0.0}, {2, 0.0}, {3, 0.0}};
  // A plan flies when its law, integrated on the SL, lands within 0.1 m and
  // 0.01 m/s of the target and 1 kg of the reported final mass
  // (solution.json `law.flies`; docs/file-formats.md).
  data.flight_tolerance.resize(nx);
  data.flight_tolerance << 0.1, 0.1, 0.01, 0.01, 1.0;
  data.tf.free = true;
  data.tf.min = positive_from_config(config, "tf_min", true);
  data.tf.max = positive_from_config(config, "tf_max");
  data.tf.value = positive_from_config(config, "tf_guess");
  if (!(data.tf.min < data.tf.max) || data.tf.value < data.tf.min || data.tf.value > data.tf.max)
    throw InputError(
        "config keys 'tf_min', 'tf_guess', 'tf_max' must satisfy tf_min <= tf_guess <= tf_max");
  data.nw = p.dispersion == Dispersion::column ? 1 : nx;
  return p;
}

}  // namespace statlin::powered_descent
