#include "knotstream/daemon/latency_histogram.hpp"

#include <gtest/gtest.h>

namespace knotstream::daemon {
namespace {

TEST(LatencyHistogram, QuantilesAreTheUpperEdgeOfTheirBinAndNeverAboveTheMax) {
  latency_histogram h;
  EXPECT_EQ(h.quantile_us(0.5), 0.0);
  // 99 fast samples at 200 µs, one slow one at 5 ms.
  for (int i = 0; i < 99; ++i) h.add_ns(200'000);
  h.add_ns(5'000'000);
  EXPECT_EQ(h.count(), 100u);
  const double p50 = h.quantile_us(0.5);
  EXPECT_GE(p50, 200.0);
  EXPECT_LE(p50, 200.0 * 1.26);  // a bin is a tenth of a decade
  EXPECT_EQ(h.quantile_us(0.99), p50);
  EXPECT_GE(h.quantile_us(1.0), 5000.0);
  EXPECT_DOUBLE_EQ(h.max_us(), 5000.0);
  EXPECT_LE(h.quantile_us(1.0), h.max_us());
  // Beyond the last edge and below the first: counted, not lost.
  h.add_ns(1'000'000'000'000);
  h.add_ns(-5);
  EXPECT_EQ(h.count(), 102u);
  EXPECT_DOUBLE_EQ(h.max_us(), 1e9);
}

}  // namespace
}  // namespace knotstream::daemon
