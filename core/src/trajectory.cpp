#include "knotstream/core/trajectory.hpp"

#include <cstring>
#include <limits>

namespace knotstream {

void trajectory::resize(std::size_t frame_count) {
  frames = frame_count;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  positions_mm.assign(frames * labels.size(), vec3{nan, nan, nan});
  valid.assign(frames * labels.size(), 0);
}

bool analog_set::identical(const analog_set& o) const {
  return rate_hz == o.rate_hz && samples_per_frame == o.samples_per_frame && labels == o.labels &&
         descriptions == o.descriptions && units == o.units && scale == o.scale && offset == o.offset &&
         general_scale == o.general_scale && stored.size() == o.stored.size() &&
         (stored.empty() || std::memcmp(stored.data(), o.stored.data(), stored.size() * sizeof(float)) == 0);
}

const std::string& trajectory::unit(std::size_t c) const {
  static const std::string mm = "mm";
  return units.empty() ? mm : units[c];
}

std::size_t trajectory::model_output_count() const {
  std::size_t n = 0;
  for (const channel_kind k : kinds) n += is_model_output(k) ? 1 : 0;
  return n;
}

trajectory trajectory::markers_only() const {
  std::vector<std::size_t> keep;
  for (std::size_t c = 0; c < labels.size(); ++c)
    if (!is_model_output(kind(c))) keep.push_back(c);
  trajectory m;
  m.rate_hz = rate_hz;
  m.first_frame = first_frame;
  m.original_units = original_units;
  m.warnings = warnings;
  m.analog = analog;
  m.parameters = parameters;
  for (const auto c : keep) m.labels.push_back(labels[c]);
  m.resize(frames);
  for (std::size_t f = 0; f < frames; ++f)
    for (std::size_t i = 0; i < keep.size(); ++i) {
      m.positions_mm[m.index(f, i)] = at(f, keep[i]);
      m.valid[m.index(f, i)] = valid[index(f, keep[i])];
    }
  return m;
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
