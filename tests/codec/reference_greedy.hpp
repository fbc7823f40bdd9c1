#pragma once
// An independent, deliberately naive implementation of the paper's greedy for the tests: after
// every insertion the natural cubic spline is solved again from scratch as a dense system with
// Eigen (one row per knot, natural end conditions as rows M_0 = 0 and M_K = 0), the whole curve is
// evaluated again, and the worst sample (earliest on ties) becomes a knot. It shares no code with
// codec/reference/src/offline.cpp.
#include <Eigen/Dense>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "knotstream/core/vec3.hpp"

namespace knotstream::test {

/// The natural cubic spline through samples[k] for k in `knots`, at every frame 0..n-1.
inline std::vector<vec3> dense_natural_spline(const std::vector<vec3>& samples, const std::vector<std::int64_t>& knots) {
  const auto k = Eigen::Index(knots.size());
  const auto n = std::int64_t(samples.size());
  Eigen::MatrixXd y(k, 3);
  for (Eigen::Index i = 0; i < k; ++i) {
    const vec3& p = samples[std::size_t(knots[std::size_t(i)])];
    y(i, 0) = p.x;
    y(i, 1) = p.y;
    y(i, 2) = p.z;
  }
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(k, 3);
  if (k >= 3) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(k, k);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(k, 3);
    a(0, 0) = 1;
    a(k - 1, k - 1) = 1;
    for (Eigen::Index i = 1; i + 1 < k; ++i) {
      const double h0 = double(knots[std::size_t(i)] - knots[std::size_t(i - 1)]);
      const double h1 = double(knots[std::size_t(i + 1)] - knots[std::size_t(i)]);
      a(i, i - 1) = h0;
      a(i, i) = 2 * (h0 + h1);
      a(i, i + 1) = h1;
      rhs.row(i) = 6 * ((y.row(i + 1) - y.row(i)) / h1 - (y.row(i) - y.row(i - 1)) / h0);
    }
    m = a.partialPivLu().solve(rhs);
  }
  std::vector<vec3> out(static_cast<std::size_t>(n));
  for (std::int64_t f = 0; f < n; ++f) {
    if (k == 1) {
      out[std::size_t(f)] = samples[std::size_t(knots[0])];
      continue;
    }
    Eigen::Index j = 0;
    while (j + 2 < k && f > knots[std::size_t(j + 1)]) ++j;
    const double h = double(knots[std::size_t(j + 1)] - knots[std::size_t(j)]);
    const double A = double(knots[std::size_t(j + 1)] - f) / h, B = double(f - knots[std::size_t(j)]) / h;
    const Eigen::RowVector3d r = A * y.row(j) + B * y.row(j + 1) +
                                 ((A * A * A - A) * m.row(j) + (B * B * B - B) * m.row(j + 1)) * h * h / 6;
    out[std::size_t(f)] = {r(0), r(1), r(2)};
  }
  return out;
}

/// The greedy: knots {0, n-1}; add the worst sample while its Euclidean error exceeds the bound.
/// `history`, when given, receives (worst frame, its error) of every step.
inline std::vector<std::int64_t> dense_reference_greedy(const std::vector<vec3>& s, double bound,
                                                        std::vector<std::pair<std::int64_t, double>>* history = nullptr) {
  const auto n = std::int64_t(s.size());
  std::vector<std::int64_t> k = n == 1 ? std::vector<std::int64_t>{0} : std::vector<std::int64_t>{0, n - 1};
  for (;;) {
    const auto rec = dense_natural_spline(s, k);
    double worst = -1;
    std::int64_t arg = -1;
    for (std::int64_t f = 0; f < n; ++f) {
      const double e = distance(rec[std::size_t(f)], s[std::size_t(f)]);
      if (e > worst) {
        worst = e;
        arg = f;
      }
    }
    if (history) history->push_back({arg, worst});
    if (!(worst > bound)) return k;
    k.insert(std::lower_bound(k.begin(), k.end(), arg), arg);
  }
}

}  // namespace knotstream::test
