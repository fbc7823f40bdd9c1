#include "knotstream/core/trajectory.hpp"

#include <limits>

namespace knotstream {

void trajectory::resize(std::size_t frame_count) {
  frames = frame_count;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  positions_mm.assign(frames * labels.size(), vec3{nan, nan, nan});
  valid.assign(frames * labels.size(), 0);
}

const std::string& trajectory::unit(std::size_t c) const {
  static const std::string mm = "mm";
  return units.empty() ? mm : units[c];
}

std::size_t trajectory::valid_count(std::size_t marker) const {
  std::size_t n = 0;
  for (std::size_t f = 0; f < frames; ++f) n += is_valid(f, marker) ? 1 : 0;
  return n;
}

frame trajectory::frame_at(std::size_t index) const {
  frame f;
  f.positions_mm.resize(labels.size());
  f.status.resize(labels.size());
  for (std::size_t m = 0; m < labels.size(); ++m) {
    f.positions_mm[m] = at(index, m);
    f.status[m] = is_valid(index, m) ? marker_status::visible : marker_status::occluded;
  }
  return f;
}

}  // namespace knotstream
