#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "knotstream/codec/offline.hpp"
#include "reference_greedy.hpp"

using namespace knotstream;
using namespace knotstream::codec;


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
  // In general the greedy does not land on the generating knots only: it inserts the worst
  // sample, which is near, not at, a knot, and never removes a knot. Here it needs 18 knots for a
  // 5-knot spline at 1e-6 mm (docs/resampling.md). It must still meet the bound.
  const std::vector<std::int64_t> knots{0, 20, 45, 70, 99};
  const std::vector<vec3> values{{0, 0, 0}, {80, -30, 10}, {-40, 60, 5}, {50, 20, -60}, {0, 0, 0}};
  const auto samples = natural_spline_samples(knots, values);
  ASSERT_EQ(samples.size(), 100u);
  EXPECT_EQ(resample_run(samples, 1e-6).size(), 18u);
  for (double bound : {1e-6, 0.1, 2.0}) {
    const auto found = resample_run(samples, bound);
    std::vector<vec3> vals;
    for (auto f : found) vals.push_back(samples[std::size_t(f)]);
    const auto rec = natural_spline_samples(found, vals);
    for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_LE(distance(rec[i], samples[i]), bound) << i;
  }
}

TEST(Offline, RandomNaturalSplinesNeedNoMoreKnotsAfterTheRemovalPass) {
  // Random natural splines (3 to 8 knots at random frames, values in ±100 mm, 80 to 230 frames)
  // at a bound far below their amplitude (1e-6 mm). The paper's greedy alone needs 2-5x their
  // knots; but its knot set always contains the generating knots (a spline through a set that
  // misses one cannot follow the jump of the third derivative there within 1e-6 mm), so the
  // documented removal pass (remove_redundant_knots, not the paper) gets back exactly the
  // generating knots, reconstructing within rounding. At bounds near the spline's own detail
  // (1e-3 .. 1 mm here) the greedy's set misses generating knots and neither the greedy nor the
  // removal pass over its knots reaches the spline's count in general: docs/resampling.md.
  std::mt19937 g(1);
  std::uniform_real_distribution<double> u(-100, 100);
  std::size_t greedy_more = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const auto n = std::int64_t(80 + g() % 150);
    const std::size_t count = 3 + g() % 6;
    std::vector<std::int64_t> knots{0, n - 1};
    while (knots.size() < count) {
      const auto f = std::int64_t(1 + g() % std::uint32_t(n - 2));
      if (std::find(knots.begin(), knots.end(), f) == knots.end()) knots.push_back(f);
    }
    std::sort(knots.begin(), knots.end());
    std::vector<vec3> values;
    for (std::size_t i = 0; i < count; ++i) values.push_back({u(g), u(g), u(g)});
    const auto samples = natural_spline_samples(knots, values);
    SCOPED_TRACE(testing::Message() << "trial " << trial << ", " << count << " knots over " << n << " frames");
    const auto found = resample_run(samples, 1e-6);
    EXPECT_TRUE(std::includes(found.begin(), found.end(), knots.begin(), knots.end()));
    greedy_more += found.size() > knots.size() ? 1 : 0;
    const auto pruned = remove_redundant_knots(samples, found, 1e-6);
    EXPECT_EQ(pruned, knots);
    std::vector<vec3> vals;
    for (auto f : pruned) vals.push_back(samples[std::size_t(f)]);
    const auto rec = natural_spline_samples(pruned, vals);
    for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_LE(distance(rec[i], samples[i]), 1e-6) << i;
  }
  EXPECT_GE(greedy_more, 25u);  // the finding: the faithful greedy alone over-counts
}

TEST(Offline, MatchesDenseReferenceGreedyOnARealisticCurve) {
  // A smooth curve with noise (deterministic generator), as a marker would be.
  std::mt19937 g(7);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<vec3> s;
  for (int f = 0; f < 120; ++f)
    s.push_back({200 * std::sin(f * 0.07) + noise(g), 90 * std::cos(f * 0.045) + noise(g), 3.0 * f + noise(g)});
  for (double bound : {0.5, 2.0, 5.0}) {
    EXPECT_EQ(resample_run(s, bound), test::dense_reference_greedy(s, bound)) << bound;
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
