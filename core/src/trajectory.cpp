#include "knotstream/core/trajectory.hpp"

#include <limits>

namespace knotstream {

void trajectory::resize(std::size_t frame_count) {
  frames = frame_count;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  positions_mm.assign(frames * labels.size(), vec3{nan, nan, nan});
  valid.assign(frames * labels.size(), 0);
}

std::size_t trajectory::valid_count(std::size_t marker) const {
  std::size_t n = 0;
  for (std::size_t f = 0; f < frames; ++f) n += is_valid(f, marker) ? 1 : 0;
  return n;
}

}  // namespace knotstream
