#include "diagnostics/accessibility.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/errors.hpp"
#include "moments/packing.hpp"
#include "montecarlo/random.hpp"

namespace statlin {

// ---- multi-indices ------------------------------------------------------------

namespace {

long long encode(const int* alpha, int n, int max_order) {
  long long code = 0;
  for (int j = n - 1; j >= 0; --j) code = code * (max_order + 1) + alpha[j];
  return code;
}

// All alpha with |alpha| = d, appended to `out`.
void enumerate_degree(int n, int d, int j, std::vector<int>& alpha, std::vector<int>& out) {
  if (j == n - 1) {
    alpha[j] = d;
    out.insert(out.end(), alpha.begin(), alpha.end());
    return;
  }
  for (int a = d; a >= 0; --a) {
    alpha[j] = a;
    enumerate_degree(n, d - a, j + 1, alpha, out);
  }
}

}  // namespace

MultiIndexTable::MultiIndexTable(int n, int max_order) : n_(n), max_order_(max_order) {
  if (n < 1 || max_order < 0) throw std::invalid_argument("MultiIndexTable: n >= 1, order >= 0");
  std::vector<int> alpha(n, 0);
  for (int d = 0; d <= max_order; ++d) {
    enumerate_degree(n, d, 0, alpha, alpha_);
    count_.push_back(static_cast<int>(alpha_.size()) / n);
  }
  const int size = count_.back();
  degree_.resize(size);
  factorial_.resize(size);
  std::vector<std::pair<long long, int>> codes;
  for (int k = 0; k < size; ++k) {
    int d = 0;
    double f = 1.0;
    for (int j = 0; j < n; ++j) {
      d += exponent(k, j);
      for (int q = 2; q <= exponent(k, j); ++q) f *= q;
    }
    degree_[k] = d;
    factorial_[k] = f;
    codes.emplace_back(encode(&alpha_[k * n], n, max_order), k);
  }
  std::sort(codes.begin(), codes.end());
  for (const auto& [c, k] : codes) {
    code_.push_back(c);
    code_index_.push_back(k);
  }
  raised_.assign(static_cast<std::size_t>(size) * n, -1);
  std::vector<int> up(n);
  for (int k = 0; k < size; ++k) {
    if (degree_[k] == max_order) continue;
    for (int j = 0; j < n; ++j) {
      for (int q = 0; q < n; ++q) up[q] = exponent(k, q) + (q == j);
      raised_[k * n + j] = index(up.data());
    }
  }
  // Pairs (a, b) with alpha_a + alpha_b = alpha_c, c in graded order.
  std::vector<int> rest(n);
  for (int c = 0; c < size; ++c) {
    // Entering degree d closes the count of terms of degree < d.
    if (c > 0 && degree_[c] > degree_[c - 1])
      product_count_.push_back(static_cast<int>(products_.size()));
    for (int a = 0; a < count_[degree_[c]]; ++a) {
      bool fits = true;
      for (int j = 0; j < n && fits; ++j) {
        rest[j] = exponent(c, j) - exponent(a, j);
        fits = rest[j] >= 0;
      }
      if (fits) products_.push_back({a, index(rest.data()), c});
    }
  }
  product_count_.push_back(static_cast<int>(products_.size()));
}

int MultiIndexTable::index(const int* alpha) const {
  int d = 0;
  for (int j = 0; j < n_; ++j) {
    if (alpha[j] < 0) return -1;
    d += alpha[j];
  }
  if (d > max_order_) return -1;
  const long long c = encode(alpha, n_, max_order_);
  const auto it = std::lower_bound(code_.begin(), code_.end(), c);
  return code_index_[it - code_.begin()];
}

// ---- bracket algebra ------------------------------------------------------------

PolynomialField truncate(const PolynomialField& X, int order, const MultiIndexTable& table) {
  if (order > X.order) throw std::invalid_argument("truncate: order above the jet's degree");
  return {order, X.coeff.topRows(table.size(order))};
}

PolynomialField lie_bracket(const PolynomialField& X, const PolynomialField& Y,
                            const MultiIndexTable& table) {
  const int r = std::min(X.order, Y.order);
  if (r < 1) throw std::invalid_argument("lie_bracket: needs jets of degree >= 1");
  const int n = table.n();
  const int out_size = table.size(r - 1);
  PolynomialField B{r - 1, Eigen::MatrixXd::Zero(out_size, n)};
  // d_j Z has coefficient (alpha_j + 1) z_{alpha + e_j} at alpha.
  Eigen::MatrixXd dX(out_size, n), dY(out_size, n);
  const int terms = table.products_up_to(r - 1);
  const auto& products = table.products();
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k < out_size; ++k) {
      const int up = table.raised(k, j);
      const double w = table.exponent(k, j) + 1.0;
      dX.row(k) = w * X.coeff.row(up);
      dY.row(k) = w * Y.coeff.row(up);
    }
    // [X, Y]_i = sum_j X_j d_j Y_i - Y_j d_j X_i, truncated at degree r - 1.
    for (int t = 0; t < terms; ++t) {
      const auto& p = products[t];
      const double xa = X.coeff(p.a, j), ya = Y.coeff(p.a, j);
      if (xa == 0.0 && ya == 0.0) continue;
      B.coeff.row(p.c) += xa * dY.row(p.b) - ya * dX.row(p.b);
    }
  }
  return B;
}

// ---- the condition at one point ---------------------------------------------------

namespace {

std::string numbers(const Eigen::VectorXd& v) {
  std::string s;
  for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v(i));
  return "(" + s + ")";
}

// A non-finite coefficient would enter the SVD as NaN and be read as rank 0.
// Seen at a point where f is not differentiable in x, and at u = 0 for |u|:
// ad::sqrt's derivative 0.5/sqrt(0) = inf times a zero seed gives NaN, though
// the control is constant.
PolynomialField checked_taylor(const VectorFieldFamily& fields, const Eigen::VectorXd& m,
                               const Eigen::VectorXd& u, const Eigen::VectorXd& scale, int order,
                               const MultiIndexTable& table) {
  PolynomialField p = fields.taylor(m.data(), u.data(), scale.data(), order, table);
  if (!p.coeff.allFinite())
    throw SolverError("accessibility: the jet of f(., u) at m = " + numbers(m) +
                      ", u = " + numbers(u) + " is not finite");
  return p;
}

// A span of jets is kept as B = U Sigma / sigma_1 from the SVD of its
// generators A = U Sigma V^T: an orthogonal recombination of the generators
// (A V), normalised per block. Three reasons against an orthonormal U:
//  * a direction of small sigma_r is computed with an error ~ eps sigma_1 /
//    sigma_r out of the span; as a unit column that error becomes a unit
//    vector of rounding noise at the next depth (measured: 1e-12 noise floors
//    with sigma_r ~ 1e-5 in the 3-jets of the feedback descent), and a kept
//    noise direction could add a false rank. Weighted by sigma_r / sigma_1 it
//    stays at eps.
//  * When nothing is dropped, V and the exterior products of the V's of the
//    inputs are orthogonal, so the singular values of the final matrix are
//    those of the raw generators (f_a - f_1 and every bracket word of the
//    samples) with each block scaled to unit size: a quantity that depends on
//    the samples, not on the reduction.
//  * Per-block normalisation removes the time unit: a depth-l bracket scales
//    like |f|^(l+1), so without it the depths of a slow system would fall
//    below the rank tolerance together.
// Directions below kDropTolerance sigma_1 are dropped (their weight is below
// rounding); a block whose sigma_1 is below kZeroBlock times its inputs' scale
// is zero (e.g. the depth-2 brackets of the double integrator), and is not
// normalised up from rounding noise.
constexpr double kDropTolerance = 1e-13;
constexpr double kZeroBlock = 1e-12;

Eigen::Map<const Eigen::VectorXd> flat(const PolynomialField& p) {
  return {p.coeff.data(), p.coeff.size()};
}

Eigen::MatrixXd weighted_basis(const Eigen::MatrixXd& A, double input_scale) {
  if (A.cols() == 0) return Eigen::MatrixXd(A.rows(), 0);
  Eigen::BDCSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU);
  const Eigen::VectorXd& s = svd.singularValues();
  if (!(s(0) > kZeroBlock * input_scale)) return Eigen::MatrixXd(A.rows(), 0);
  int r = 0;
  while (r < s.size() && s(r) > kDropTolerance * s(0)) ++r;
  return svd.matrixU().leftCols(r) * (s.head(r) / s(0)).asDiagonal();
}

std::vector<PolynomialField> as_fields(const Eigen::MatrixXd& basis, int order, int rows, int n) {
  std::vector<PolynomialField> out;
  for (int c = 0; c < basis.cols(); ++c)
    out.push_back({order, Eigen::Map<const Eigen::MatrixXd>(basis.col(c).data(), rows, n)});
  return out;
}

// (X(m), vech(DX + DX^T)) of a jet: the P-part of the SL field at P = I.
Eigen::VectorXd sl_image(const PolynomialField& p, const MultiIndexTable& table) {
  const int n = table.n();
  Eigen::VectorXd v(n + packed_size(n));
  Eigen::MatrixXd DX(n, n);
  for (int i = 0; i < n; ++i) {
    v(i) = p.coeff(0, i);
    for (int j = 0; j < n; ++j) DX(i, j) = p.coeff(table.raised(0, j), i);
  }
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) v(n + packed_index(i, j, n)) = DX(i, j) + DX(j, i);
  return v;
}

}  // namespace

RankDecision decide_rank(const Eigen::MatrixXd& M, double rank_tolerance) {
  RankDecision d;
  if (M.rows() == 0 || M.cols() == 0) return d;
  // One-sided Jacobi: small singular values to high relative accuracy, which
  // is what the decision reads.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
  const Eigen::VectorXd& s = svd.singularValues();
  d.singular_values.assign(s.data(), s.data() + s.size());
  if (!(s(0) > 0.0)) return d;
  while (d.rank < s.size() && s(d.rank) > rank_tolerance * s(0)) ++d.rank;
  const double floor = std::numeric_limits<double>::epsilon() * s(0);
  const double next = d.rank < s.size() ? s(d.rank) : 0.0;
  d.gap = s(d.rank - 1) / std::max(next, floor);
  return d;
}

PointAccessibility accessibility_at(const VectorFieldFamily& fields, const Eigen::VectorXd& m,
                                    const std::vector<Eigen::VectorXd>& controls,
                                    const Eigen::VectorXd& state_scale, int depth,
                                    double rank_tolerance) {
  const int n = fields.nx();
  if (m.size() != n || state_scale.size() != n)
    throw std::invalid_argument("accessibility_at: m and state_scale need nx entries");
  if (depth < 0 || depth > kMaxBracketDepth)
    throw std::invalid_argument("accessibility_at: depth out of range");
  if (controls.empty()) throw std::invalid_argument("accessibility_at: no controls");
  const int order = depth + 1;
  const MultiIndexTable table(n, order);
  const int k = static_cast<int>(controls.size());

  std::vector<PolynomialField> f;
  for (const auto& u : controls) {
    if (u.size() != fields.nu()) throw std::invalid_argument("accessibility_at: control size");
    f.push_back(checked_taylor(fields, m, u, state_scale, order, table));
  }
  const int rows = table.size(order);
  Eigen::MatrixXd A(rows * n, k), D(rows * n, std::max(k - 1, 0));
  for (int a = 0; a < k; ++a) A.col(a) = flat(f[a]);
  for (int a = 1; a < k; ++a) D.col(a - 1) = A.col(a) - A.col(0);
  const double scale0 = A.colwise().norm().maxCoeff();
  // Brackets only see span 𝔣, so its basis Z stands for the samples;
  // differences enter I(𝔣) directly and are never bracketed.
  const std::vector<PolynomialField> Z = as_fields(weighted_basis(A, scale0), order, rows, n);
  const Eigen::MatrixXd diff = weighted_basis(D, scale0);

  PointAccessibility result;
  result.m = m;
  result.span_dimensions.push_back(static_cast<int>(diff.cols()));
  std::vector<Eigen::VectorXd> images;
  for (const auto& p : as_fields(diff, order, rows, n)) images.push_back(sl_image(p, table));

  // Depth l: [z, y] for z in Z and y in the basis of depth l - 1 (Z itself at
  // l = 1, where antisymmetry leaves the pairs c < d), as jets of degree order - l.
  std::vector<PolynomialField> level = Z;
  for (int l = 1; l <= depth; ++l) {
    const int out_order = order - l;
    const int out_rows = table.size(out_order);
    std::vector<PolynomialField> raw;
    for (std::size_t c = 0; c < Z.size(); ++c) {
      const PolynomialField z = truncate(Z[c], out_order + 1, table);
      for (std::size_t b = (l == 1 ? c + 1 : 0); b < level.size(); ++b)
        raw.push_back(lie_bracket(z, level[b], table));
    }
    Eigen::MatrixXd R(out_rows * n, raw.size());
    for (std::size_t q = 0; q < raw.size(); ++q) R.col(q) = flat(raw[q]);
    // Inputs of unit size: brackets that do not vanish are O(1).
    const Eigen::MatrixXd basis = weighted_basis(R, 1.0);
    level = as_fields(basis, out_order, out_rows, n);
    result.span_dimensions.push_back(static_cast<int>(level.size()));
    for (const auto& p : level) images.push_back(sl_image(p, table));
    if (level.empty()) {
      for (int rest = l + 1; rest <= depth; ++rest) result.span_dimensions.push_back(0);
      break;
    }
  }

  // The columns are normalised per block (see weighted_basis), not one by
  // one: a column of small image rescaled to unit norm would lift its
  // rounding noise into the singular values the decision reads.
  Eigen::MatrixXd M(n + packed_size(n), images.size());
  for (std::size_t q = 0; q < images.size(); ++q) M.col(q) = images[q];
  result.sl = decide_rank(M, rank_tolerance);
  result.unperturbed = decide_rank(M.topRows(n), rank_tolerance);
  return result;
}

PolynomialField nested_bracket(const VectorFieldFamily& fields, const Eigen::VectorXd& m,
                               const std::vector<Eigen::VectorXd>& word,
                               const Eigen::VectorXd& state_scale) {
  if (word.empty() || static_cast<int>(word.size()) > kMaxTaylorOrder)
    throw std::invalid_argument("nested_bracket: 1..kMaxTaylorOrder controls");
  const int order = static_cast<int>(word.size());
  const MultiIndexTable table(fields.nx(), order);
  PolynomialField B = checked_taylor(fields, m, word.back(), state_scale, order, table);
  for (int q = order - 2; q >= 0; --q) {
    const PolynomialField g = checked_taylor(fields, m, word[q], state_scale, order, table);
    B = lie_bracket(truncate(g, B.order, table), B, table);
  }
  return B;
}

// ---- sampling ---------------------------------------------------------------------

AccessibilitySampling default_sampling(const ProblemData& data) {
  const int n = static_cast<int>(data.m0.size());
  AccessibilitySampling s;
  s.state_scale.resize(n);
  for (int i = 0; i < n; ++i) {
    double scale = std::max(1.0, std::abs(data.m0(i)));
    if (data.P0.rows() == n) scale = std::max(scale, std::sqrt(std::max(0.0, data.P0(i, i))));
    s.state_scale(i) = scale;
  }
  s.m_lower = data.m0 - 0.5 * s.state_scale;
  s.m_upper = data.m0 + 0.5 * s.state_scale;
  const int nu = static_cast<int>(data.control_names.size());
  s.u_lower.resize(nu);
  s.u_upper.resize(nu);
  for (int i = 0; i < nu; ++i) {
    const double guess = data.u_guess.size() == nu ? data.u_guess(i) : 0.0;
    const double window = std::max(1.0, std::abs(guess));
    const double lo = data.u_lower.size() == nu ? data.u_lower(i) : -INFINITY;
    const double hi = data.u_upper.size() == nu ? data.u_upper(i) : INFINITY;
    s.u_lower(i) = std::isfinite(lo) ? lo : guess - window;
    s.u_upper(i) = std::isfinite(hi) ? hi : guess + window;
  }
  return s;
}

namespace {

void check_box(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const char* what) {
  if (lo.size() != hi.size()) throw std::invalid_argument(std::string(what) + " box sizes differ");
  for (int i = 0; i < lo.size(); ++i)
    if (!std::isfinite(lo(i)) || !std::isfinite(hi(i)) || lo(i) > hi(i))
      throw InputError(std::string("accessibility: the ") + what + " sampling box is not finite");
}

}  // namespace

std::vector<Eigen::VectorXd> sample_controls(const AccessibilitySampling& sampling, int count,
                                             std::uint64_t seed) {
  check_box(sampling.u_lower, sampling.u_upper, "control");
  SampleStream stream(seed, 0);
  std::vector<Eigen::VectorXd> out;
  const long max_draws = 1000L * std::max(count, 1);
  Eigen::VectorXd u(sampling.u_lower.size());
  for (long draw = 0; static_cast<int>(out.size()) < count; ++draw) {
    if (draw == max_draws)
      throw InputError("accessibility: no admissible control in " + std::to_string(max_draws) +
                       " draws from the sampling box");
    for (int i = 0; i < u.size(); ++i)
      u(i) = sampling.u_lower(i) + (sampling.u_upper(i) - sampling.u_lower(i)) * stream.uniform();
    if (!sampling.admissible || sampling.admissible(u)) out.push_back(u);
  }
  return out;
}

std::vector<Eigen::VectorXd> sample_points(const AccessibilitySampling& sampling, int count,
                                           std::uint64_t seed) {
  check_box(sampling.m_lower, sampling.m_upper, "point");
  SampleStream stream(seed, 1);
  std::vector<Eigen::VectorXd> out;
  for (int q = 0; q < count; ++q) {
    Eigen::VectorXd m(sampling.m_lower.size());
    for (int i = 0; i < m.size(); ++i)
      m(i) = sampling.m_lower(i) + (sampling.m_upper(i) - sampling.m_lower(i)) * stream.uniform();
    out.push_back(m);
  }
  return out;
}

// ---- report --------------------------------------------------------------------------

AccessibilityReport accessibility_report(const VectorFieldFamily& fields,
                                         const AccessibilitySampling& sampling,
                                         const AccessibilityOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  AccessibilityReport r;
  r.options = options;
  if (options.points < 1) throw InputError("--points must be at least 1");
  if (options.depth < 0 || options.depth > kMaxBracketDepth)
    throw InputError("--depth must lie in 0.." + std::to_string(kMaxBracketDepth));
  if (options.controls == 0) r.options.controls = 2 * fields.nu() + 2;
  if (r.options.controls < 2) throw InputError("--controls must be at least 2 (0: 2 nu + 2)");
  if (!(options.rank_tolerance > 0.0 && options.rank_tolerance < 1.0))
    throw InputError("--rank-tol must lie in (0, 1)");
  const int n = fields.nx();
  if (sampling.state_scale.size() != n || sampling.u_lower.size() != fields.nu())
    throw std::invalid_argument("accessibility_report: sampling does not match the fields");
  if (!(sampling.state_scale.array() > 0.0).all())
    throw InputError("accessibility: state scales must be positive");

  r.target = n + packed_size(n);
  r.unperturbed_target = n;
  r.state_scale = sampling.state_scale;
  r.controls = sample_controls(sampling, r.options.controls, options.seed);
  for (const auto& m : sample_points(sampling, options.points, options.seed))
    r.points.push_back(accessibility_at(fields, m, r.controls, sampling.state_scale, options.depth,
                                        options.rank_tolerance));
  r.min_rank = r.min_unperturbed_rank = std::numeric_limits<int>::max();
  for (const auto& p : r.points) {
    r.min_rank = std::min(r.min_rank, p.sl.rank);
    r.max_rank = std::max(r.max_rank, p.sl.rank);
    r.min_unperturbed_rank = std::min(r.min_unperturbed_rank, p.unperturbed.rank);
    r.max_unperturbed_rank = std::max(r.max_unperturbed_rank, p.unperturbed.rank);
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

nlohmann::json accessibility_json(const AccessibilityReport& report, const std::string& problem) {
  auto vec = [](const Eigen::VectorXd& v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  nlohmann::json j;
  j["problem"] = problem;
  j["target"] = report.target;
  j["min_rank"] = report.min_rank;
  j["max_rank"] = report.max_rank;
  j["unperturbed_target"] = report.unperturbed_target;
  j["unperturbed_min_rank"] = report.min_unperturbed_rank;
  j["unperturbed_max_rank"] = report.max_unperturbed_rank;
  j["depth"] = report.options.depth;
  j["seed"] = report.options.seed;
  j["rank_tolerance"] = report.options.rank_tolerance;
  j["state_scale"] = vec(report.state_scale);
  j["controls"] = nlohmann::json::array();
  for (const auto& u : report.controls) j["controls"].push_back(vec(u));
  j["points"] = nlohmann::json::array();
  for (const auto& p : report.points) {
    nlohmann::json q;
    q["m"] = vec(p.m);
    q["rank"] = p.sl.rank;
    q["singular_values"] = p.sl.singular_values;
    q["gap"] = p.sl.gap;
    q["unperturbed_rank"] = p.unperturbed.rank;
    q["unperturbed_singular_values"] = p.unperturbed.singular_values;
    q["unperturbed_gap"] = p.unperturbed.gap;
    q["span_dimensions"] = p.span_dimensions;
    j["points"].push_back(q);
  }
  j["wall_s"] = report.wall_s;
  return j;
}

}  // namespace statlin
