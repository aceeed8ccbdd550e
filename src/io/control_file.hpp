#pragma once
// The control file `simulate` reads (docs/file-formats.md): a CSV with header
// t,<control columns> in the exported form, strictly increasing t from 0.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "integrators/control_law.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

struct ControlFile {
  ControlLaw law;   // piecewise linear on normalised time s = t / tf
  double tf = 0.0;  // the file's last time
};

// InputError naming the file (and the line) for a wrong header, fewer than two
// rows, a first time other than 0 or a time grid that does not increase.
ControlFile read_control_file(const std::string& path, const Ocp& ocp);

// The same law from its samples: times t (K) and the controls u (nu x K, the
// exported form), with the file's checks (and finite values); `source` names
// the samples in the messages.
ControlFile control_from_samples(const std::vector<double>& t, const Eigen::MatrixXd& u,
                                 const Ocp& ocp, const std::string& source);

}  // namespace statlin
