#pragma once
// Reading the matrices of a problem from its config, with the checks that
// every model needs (shape, symmetry, definiteness), each naming its key.
#include <Eigen/Dense>
#include <string>

#include "config/config.hpp"

namespace statlin {

// A covariance: n entries (the diagonal) or n*n entries (row-major); must be
// symmetric and positive semi-definite.
Eigen::MatrixXd covariance_from_config(const Config& config, const std::string& key, int n);

// A diagonal weight with n non-negative entries, times `scale`.
Eigen::MatrixXd diagonal_weight_from_config(const Config& config, const std::string& key, int n,
                                            double scale = 1.0);

// A vector of exactly n entries.
Eigen::VectorXd vector_from_config(const Config& config, const std::string& key, int n);

// A number that must be positive (or non-negative when `allow_zero`).
double positive_from_config(const Config& config, const std::string& key, bool allow_zero = false);

}  // namespace statlin
