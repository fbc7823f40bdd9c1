#pragma once
/// \file
/// Frames of a trajectory as a source would deliver them, for tests that push frames through the
/// session pipeline themselves.

#include <cstddef>
#include <cstdint>

#include "knotstream/core/frame.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::test {

/// Row `i` of `t` as device frame `counter`: device time 1 ms per counter, host time the same in
/// ns, each marker visible where `t` has it and occluded elsewhere.
inline frame frame_of(const trajectory& t, std::size_t i, std::uint64_t counter) {
  frame f;
  f.counter = counter;
  f.device_time_us = counter * 1000;
  f.host_time_ns = static_cast<std::int64_t>(counter) * 1'000'000;
  for (std::size_t m = 0; m < t.marker_count(); ++m) {
    f.positions_mm.push_back(t.at(i, m));
    f.status.push_back(t.is_valid(i, m) ? marker_status::visible : marker_status::occluded);
  }
  return f;
}

}  // namespace knotstream::test
