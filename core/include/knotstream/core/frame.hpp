#pragma once
/// \file
/// frame: one capture instant of every marker, as a frame source (device driver or replay)
/// hands it to the daemon and the codec.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "knotstream/core/vec3.hpp"

namespace knotstream {

/// What the device says of one marker in one frame. Serialised: values never renumbered.
enum class marker_status : std::uint8_t {
  occluded = 0,     ///< not seen: the position is meaningless
  visible = 1,      ///< a measured position
  low_quality = 2,  ///< measured, but the device flags it (few cameras, high residual)
};

/// One frame of all markers. Plain value type.
struct frame {
  std::uint64_t counter = 0;         ///< device frame counter, unwrapped to 64 bits (monotonic)
  std::uint64_t device_time_us = 0;  ///< device timestamp, microseconds
  std::int64_t host_time_ns = 0;     ///< host monotonic receive time, nanoseconds (0: unknown)
  std::vector<vec3> positions_mm;    ///< one per marker
  std::vector<marker_status> status; ///< one per marker

  [[nodiscard]] std::size_t marker_count() const { return positions_mm.size(); }
  /// A sample the codec must reproduce: seen by the device and with finite coordinates.
  [[nodiscard]] bool valid(std::size_t marker) const {
    return status[marker] != marker_status::occluded && positions_mm[marker].finite();
  }
};

}  // namespace knotstream
