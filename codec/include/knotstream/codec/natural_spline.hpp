#pragma once
/// \file
/// The offline modes' curve: an interpolating natural cubic spline over frame time (the seed
/// paper's). This header holds the one moment solver and the one evaluation routine that the
/// paper's greedy, the offline and sync encoders' error check and the decoder all use, so the
/// encoder's check is the decoder's arithmetic bit for bit (IEEE-754 double, no fused
/// multiply-add: the project builds with -ffp-contract=off; only +, -, *, /).

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// Second derivatives M (mm/frame², one per knot, M[0] = M[K-1] = 0) of the natural cubic spline
/// through (x[i], y[i]), x strictly increasing: the tridiagonal system
/// h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 ((y[i+1]-y[i])/h[i] - (y[i]-y[i-1])/h[i-1])
/// solved by the Thomas algorithm, x, y and z at once. Fewer than three knots: all zero.
/// `cp` and `dp` are scratch buffers (reused to avoid allocations).
inline void natural_moments(std::span<const std::int64_t> x, std::span<const vec3> y, std::vector<vec3>& m,
                            std::vector<double>& cp, std::vector<vec3>& dp) {
  const std::size_t n = x.size();
  m.assign(n, vec3{});
  if (n < 3) return;
  cp.assign(n, 0.0);
  dp.assign(n, vec3{});
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = double(x[i] - x[i - 1]), h1 = double(x[i + 1] - x[i]);
    const vec3 r = 6.0 * ((1.0 / h1) * (y[i + 1] - y[i]) - (1.0 / h0) * (y[i] - y[i - 1]));
    const double b = 2.0 * (h0 + h1);
    const double a = i > 1 ? h0 : 0.0;
    const double denom = b - a * cp[i - 1];
    cp[i] = h1 / denom;
    const vec3 prev = i > 1 ? dp[i - 1] : vec3{};
    dp[i] = (1.0 / denom) * (r - a * prev);
  }
  m[n - 2] = dp[n - 2];
  for (std::size_t i = n - 2; i-- > 1;) m[i] = dp[i] - cp[i] * m[i + 1];
}

/// The spline on the segment [xa, xb] at frame time f (xa <= f <= xb): with h = xb - xa,
/// A = (xb - f)/h, B = (f - xa)/h: A ya + B yb + ((A³ - A) h²/6) ma + ((B³ - B) h²/6) mb.
/// At f = xa it returns ya exactly.
inline vec3 natural_eval(std::int64_t xa, std::int64_t xb, const vec3& ya, const vec3& yb, const vec3& ma,
                         const vec3& mb, double f) {
  const double h = double(xb - xa);
  const double A = (double(xb) - f) / h, B = (f - double(xa)) / h;
  const double ca = (A * A * A - A) * h * h / 6.0, cb = (B * B * B - B) * h * h / 6.0;
  return A * ya + B * yb + ca * ma + cb * mb;
}

}  // namespace knotstream::codec
