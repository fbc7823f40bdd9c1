#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "knotstream/codec/offline.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {

// Independent reference: dense natural-spline solve (full matrix, Gaussian elimination) and the
// greedy re-solving the whole curve after every insertion.
std::vector<double> dense_spline(const std::vector<std::int64_t>& x, const std::vector<double>& y, std::int64_t n) {
  const std::size_t k = x.size();
  std::vector<double> m(k, 0.0);
  if (k >= 3) {
    const std::size_t u = k - 2;
    std::vector<std::vector<double>> a(u, std::vector<double>(u + 1, 0.0));
    for (std::size_t r = 0; r < u; ++r) {
      const std::size_t i = r + 1;
      const double h0 = double(x[i] - x[i - 1]), h1 = double(x[i + 1] - x[i]);
      if (r > 0) a[r][r - 1] = h0;
      a[r][r] = 2 * (h0 + h1);
      if (r + 1 < u) a[r][r + 1] = h1;
      a[r][u] = 6 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
    }
    for (std::size_t c = 0; c < u; ++c)
      for (std::size_t r = c + 1; r < u; ++r) {
        const double f = a[r][c] / a[c][c];
        for (std::size_t q = c; q <= u; ++q) a[r][q] -= f * a[c][q];
      }
    for (std::size_t c = u; c-- > 0;) {
      double s = a[c][u];
      for (std::size_t q = c + 1; q < u; ++q) s -= a[c][q] * m[q + 1];
      m[c + 1] = s / a[c][c];
    }
  }
  std::vector<double> out(static_cast<std::size_t>(n));
  std::size_t seg = 0;
  for (std::int64_t f = 0; f < n; ++f) {
    while (seg + 2 < k && f > x[seg + 1]) ++seg;
    if (k == 1) { out[std::size_t(f)] = y[0]; continue; }
    const double h = double(x[seg + 1] - x[seg]);
    const double A = double(x[seg + 1] - f) / h, B = double(f - x[seg]) / h;
    out[std::size_t(f)] = A * y[seg] + B * y[seg + 1] + ((A * A * A - A) * m[seg] + (B * B * B - B) * m[seg + 1]) * h * h / 6;
  }
  return out;
}

std::vector<std::int64_t> reference_greedy(const std::vector<vec3>& s, double bound) {
  const auto n = std::int64_t(s.size());
  std::vector<std::int64_t> k{0, n - 1};
  for (;;) {
    std::vector<double> ys[3];
    for (int a = 0; a < 3; ++a) {
      std::vector<double> y;
      for (auto i : k) y.push_back(a == 0 ? s[std::size_t(i)].x : a == 1 ? s[std::size_t(i)].y : s[std::size_t(i)].z);
      ys[a] = dense_spline(k, y, n);
    }
    double worst = -1;
    std::int64_t arg = -1;
    for (std::int64_t f = 0; f < n; ++f) {
      const vec3 r{ys[0][std::size_t(f)], ys[1][std::size_t(f)], ys[2][std::size_t(f)]};
      const double e = distance(r, s[std::size_t(f)]);
      if (e > worst) { worst = e; arg = f; }
    }
    if (!(worst > bound)) return k;
    k.insert(std::lower_bound(k.begin(), k.end(), arg), arg);
  }
}

}  // namespace

TEST(Offline, SamplesOfANaturalSplineNeedNoMoreKnotsThanIt) {
  // Where the spline's largest deviations sit on its knots, the greedy finds exactly those knots:
  // a straight line (2 knots) and a symmetric single bump (3 knots; the peak is the knot).
  {
    const std::vector<std::int64_t> knots{0, 60};
    const std::vector<vec3> values{{1, 2, 3}, {61, -58, 33}};
    const auto samples = natural_spline_samples(knots, values);
    EXPECT_EQ(resample_run(samples, 1e-9), knots);
  }
  {
    const std::vector<std::int64_t> knots{0, 40, 80};
    const std::vector<vec3> values{{0, 0, 0}, {50, -20, 10}, {0, 0, 0}};
    const auto samples = natural_spline_samples(knots, values);
    EXPECT_EQ(resample_run(samples, 1e-9), knots);
  }
}

TEST(Offline, GeneralSplineIsReconstructedWithinTheBound) {
  // In general the greedy does not land on the generating knots (it inserts the worst sample,
  // which is near, not at, a knot) and never removes a knot: here it needs 18 knots for a
  // 5-knot spline (recorded in docs/resampling.md). It must still meet the bound.
  const std::vector<std::int64_t> knots{0, 20, 45, 70, 99};
  const std::vector<vec3> values{{0, 0, 0}, {80, -30, 10}, {-40, 60, 5}, {50, 20, -60}, {0, 0, 0}};
  const auto samples = natural_spline_samples(knots, values);
  ASSERT_EQ(samples.size(), 100u);
  for (double bound : {1e-6, 0.1, 2.0}) {
    const auto found = resample_run(samples, bound);
    std::vector<vec3> vals;
    for (auto f : found) vals.push_back(samples[std::size_t(f)]);
    const auto rec = natural_spline_samples(found, vals);
    for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_LE(distance(rec[i], samples[i]), bound) << i;
  }
}

TEST(Offline, MatchesDenseReferenceGreedyOnARealisticCurve) {
  // A smooth curve with noise (deterministic generator), as a marker would be.
  std::mt19937 g(7);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<vec3> s;
  for (int f = 0; f < 120; ++f)
    s.push_back({200 * std::sin(f * 0.07) + noise(g), 90 * std::cos(f * 0.045) + noise(g), 3.0 * f + noise(g)});
  for (double bound : {0.5, 2.0, 5.0}) {
    EXPECT_EQ(resample_run(s, bound), reference_greedy(s, bound)) << bound;
  }
}

TEST(Offline, ErrorBoundHoldsAndCountsKnots) {
  trajectory t;
  t.rate_hz = 100;
  t.labels = {"a", "b"};
  t.resize(200);
  for (std::size_t f = 0; f < 200; ++f) {
    t.positions_mm[t.index(f, 0)] = {100 * std::sin(double(f) * 0.05), 0, 0};
    t.valid[t.index(f, 0)] = 1;
    if (f < 80 || f > 120) {  // marker b has a gap
      t.positions_mm[t.index(f, 1)] = {0, 50 * std::cos(double(f) * 0.1), 1};
      t.valid[t.index(f, 1)] = 1;
    }
  }
  const auto r = resample_offline(t, 1.0);
  EXPECT_LE(r.max_error_mm, 1.0);
  EXPECT_EQ(r.runs.size(), 3u);
  EXPECT_DOUBLE_EQ(r.paper_cr, 3.0 * 200 / (2.0 * double(r.total_knots)));
  const auto rec = reconstruct_offline(t, r);
  for (std::size_t f = 0; f < 200; ++f) {
    EXPECT_EQ(rec.valid[rec.index(f, 1)], t.valid[t.index(f, 1)]);
  }
  const auto s = resample_sync(t, 1.0);
  EXPECT_LE(s.max_error_mm, 1.0);
  EXPECT_GE(s.key_frames.size(), 4u);  // both run ends of b and the ends of a
  EXPECT_DOUBLE_EQ(s.paper_cr, 200.0 / double(s.key_frames.size()));
}
