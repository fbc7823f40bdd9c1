#pragma once
/// \file
/// link_budget: can a link carry a rate × marker count? (docs/device.md §4). Pure.

#include <cstddef>
#include <cstdint>
#include <string>

#include "knotstream/core/result.hpp"
#include "knotstream/packets/wire.hpp"

namespace knotstream::packets {

/// Share of a serial line's raw byte rate a configuration may use.
inline constexpr double k_serial_usable_share = 0.9;

/// What a configuration needs of a link and what the link offers.
struct link_need {
  double bytes_per_frame = 0;
  double needed_bytes_per_s = 0;   ///< bytes_per_frame × rate
  double needed_baud = 0;          ///< 10 bits per byte (8N1)
  double usable_bytes_per_s = 0;   ///< 90 % of baud / 10; infinity for USB (baud 0)
  bool fits = true;
};

/// Budget of `markers` markers in encoding `e` at `rate_hz` over a serial line of `baud` bits/s
/// (baud 0 = USB, which always fits).
[[nodiscard]] link_need link_budget(std::uint32_t baud, std::size_t markers, encoding e, double rate_hz);

/// Ok when the link carries the configuration, else an error naming the numbers and what to do.
result<void> check_link(std::uint32_t baud, std::size_t markers, encoding e, double rate_hz);

/// Most markers that fit `baud` at `rate_hz` in encoding `e` (capped at k_max_markers).
[[nodiscard]] std::size_t max_markers(std::uint32_t baud, encoding e, double rate_hz);

/// "int32", "int24" or "float32".
[[nodiscard]] const char* encoding_name(encoding e);

}  // namespace knotstream::packets
