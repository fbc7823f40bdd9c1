#pragma once
/// \file
/// latency_histogram: a fixed-size log histogram of durations (10 bins per decade, 1 µs to 100 s)
/// for the daemon's own timings (STATS, metrics). Pure value type; adding is O(1), a quantile
/// O(bins), memory constant however long the daemon runs. A quantile is the upper edge of its bin
/// (at most 26 % above the true value).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace knotstream::daemon {

class latency_histogram {
 public:
  static constexpr int k_bins_per_decade = 10;
  static constexpr int k_bins = 8 * k_bins_per_decade + 1;  // [1 µs, 100 s), last: beyond

  void add_ns(std::int64_t ns) {
    const double us = double(ns) / 1e3;
    int b = us <= 1.0 ? 0 : int(std::floor(std::log10(us) * k_bins_per_decade)) + 1;
    if (b >= k_bins) b = k_bins - 1;
    ++counts_[std::size_t(b)];
    ++count_;
    if (ns > max_ns_) max_ns_ = ns;
  }
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] double max_us() const noexcept { return double(max_ns_) / 1e3; }
  /// The upper edge (µs) of the bin holding quantile q (0 < q <= 1); 0 when empty.
  [[nodiscard]] double quantile_us(double q) const noexcept {
    if (count_ == 0) return 0;
    const double want = q * double(count_);
    std::uint64_t seen = 0;
    for (int b = 0; b < k_bins; ++b) {
      seen += counts_[std::size_t(b)];
      if (double(seen) >= want) return std::min(upper_us(b), max_us());
    }
    return max_us();
  }

 private:
  static double upper_us(int b) { return std::pow(10.0, double(b) / k_bins_per_decade); }
  std::array<std::uint64_t, k_bins> counts_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace knotstream::daemon
