// Internals of the stream format that the corpus tests cannot reach at their edges: the
// stream-constant divider must round exactly as div_round does, and abs64 must saturate.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "stream_format.hpp"

namespace knotstream::codec::detail {
namespace {

TEST(FormatInternals, Abs64SaturatesAndIsExact) {
  constexpr auto lo = std::numeric_limits<std::int64_t>::min();
  constexpr auto hi = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(abs64(0), 0);
  EXPECT_EQ(abs64(-1), 1);
  EXPECT_EQ(abs64(7), 7);
  EXPECT_EQ(abs64(-(std::int64_t(1) << 61)), std::int64_t(1) << 61);
  EXPECT_EQ(abs64(hi), hi);
  EXPECT_EQ(abs64(-hi), hi);
  EXPECT_EQ(abs64(lo), hi);
}

// Divisors 1..300, powers of two and their neighbours up to 65536 (the descriptor's limit) and 200
// random ones; dividends from 0 to 3d, on both sides of the 2^48 switch to division, exact ties
// (k·d ± d/2), up to 2^60 (the largest |v·dt| the grammar forms is 2^40 · 2^20), and random.
TEST(FormatInternals, RoundDividerEqualsDivRound) {
  std::mt19937_64 rng(12345);
  std::vector<std::int64_t> divisors;
  for (std::int64_t d = 1; d <= 300; ++d) divisors.push_back(d);
  for (std::int64_t d : {1000, 4095, 4096, 4097, 32767, 32768, 65535, 65536}) divisors.push_back(d);
  for (int i = 0; i < 200; ++i) divisors.push_back(1 + std::int64_t(rng() % 65536));
  std::size_t checked = 0;
  for (const std::int64_t d : divisors) {
    const round_divider div(d);
    auto check = [&](std::int64_t a) {
      for (const std::int64_t x : {a, -a}) {
        ASSERT_EQ(div(x), div_round(x, d)) << "a = " << x << ", d = " << d;
        ++checked;
      }
    };
    for (std::int64_t a = 0; a < 3 * d + 3; ++a) check(a);
    for (const int bits : {20, 30, 40, 47, 48, 49, 60}) {
      const std::int64_t base = std::int64_t(1) << bits;
      for (std::int64_t off = -3 * d; off <= 3 * d; off += std::max<std::int64_t>(1, d / 4)) check(base + off);
      const std::int64_t k = base / d;
      for (const std::int64_t t : {k * d + d / 2, k * d + d / 2 - 1, k * d + d / 2 + 1, k * d - d / 2}) check(t);
    }
    for (int i = 0; i < 200; ++i) check(std::int64_t(rng() >> (4 + rng() % 56)));
  }
  EXPECT_GT(checked, std::size_t(1000000));
}

}  // namespace
}  // namespace knotstream::codec::detail
