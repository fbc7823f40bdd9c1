#include "tiled_recording.hpp"

#include <algorithm>
#include <cmath>

namespace knotstream::bench {
namespace {

// Deterministic, well-spread fractions in [0, 1) (the golden-ratio sequence).
double spread(std::size_t i) {
  const double g = 0.6180339887498949;
  const double x = double(i + 1) * g;
  return x - std::floor(x);
}

// A source sample, or nullptr when it is missing (invalid or not finite).
const vec3* sample(const trajectory& t, std::ptrdiff_t f, std::size_t m) {
  if (f < 0 || std::size_t(f) >= t.frames) return nullptr;
  const auto i = t.index(std::size_t(f), m);
  if (t.valid[i] == 0 || !t.positions_mm[i].finite()) return nullptr;
  return &t.positions_mm[i];
}

// Position of marker m at source frame time u (fractional frames), nullopt-like via `ok`.
bool interpolate(const trajectory& t, std::size_t m, double u, vec3& out) {
  const auto i = static_cast<std::ptrdiff_t>(std::floor(u));
  const double a = u - double(i);
  const vec3* p1 = sample(t, i, m);
  const vec3* p2 = sample(t, i + 1, m);
  if (p1 == nullptr) return false;
  if (a == 0.0) {
    out = *p1;
    return true;
  }
  if (p2 == nullptr) return false;
  const vec3* p0 = sample(t, i - 1, m);
  const vec3* p3 = sample(t, i + 2, m);
  if (p0 == nullptr || p3 == nullptr) {
    out = (1.0 - a) * *p1 + a * *p2;
    return true;
  }
  // Catmull-Rom: the cubic through p1 and p2 with tangents (p2 - p0) / 2 and (p3 - p1) / 2.
  const double a2 = a * a, a3 = a2 * a;
  out = 0.5 * ((2.0 * *p1) + a * (*p2 - *p0) + a2 * (2.0 * *p0 - 5.0 * *p1 + 4.0 * *p2 - *p3) +
               a3 * (3.0 * *p1 - *p0 - 3.0 * *p2 + *p3));
  return true;
}

}  // namespace

tiled_recording make_tiled_recording(const std::vector<tile_source>& sources,
                                     const tile_options& o) {
  tiled_recording out;
  std::size_t available = 0;
  for (const auto& s : sources) {
    if (s.recording.duration_s() < o.window_s + 2.0 / s.recording.rate_hz) return out;
    available += s.recording.marker_count();
  }
  if (available == 0 || o.markers == 0 || !(o.rate_hz > 0) || !(o.window_s > 0)) return out;

  for (std::size_t k = 0; out.channels.size() < o.markers; ++k) {
    const std::size_t copy = k / available;
    std::size_t r = k % available, src = 0;
    while (r >= sources[src].recording.marker_count()) r -= sources[src++].recording.marker_count();
    out.channels.push_back({src, r, copy});
    std::string label = sources[src].name + "." + sources[src].recording.labels[r];
    if (copy > 0) label += "#" + std::to_string(copy);
    out.recording.labels.push_back(std::move(label));
  }

  trajectory& t = out.recording;
  t.rate_hz = o.rate_hz;
  t.first_frame = 1;
  t.original_units = "mm";
  const auto frames = static_cast<std::size_t>(std::llround(2.0 * o.window_s * o.rate_hz));
  t.resize(frames);
  const double period = 2.0 * o.window_s;
  for (std::size_t c = 0; c < out.channels.size(); ++c) {
    const auto& ch = out.channels[c];
    const trajectory& s = sources[ch.source].recording;
    // Where this file's window starts, and the phase of this (file, copy) in the ping-pong.
    const double last_start = s.duration_s() - o.window_s - 2.0 / s.rate_hz;
    const double start = std::max(0.0, last_start) * spread(ch.source);
    const double phase = period * spread(ch.source * 7 + ch.copy * 13 + 3);
    const vec3 shift{0, 1500.0 * double(ch.copy), 0};
    for (std::size_t f = 0; f < frames; ++f) {
      double x = std::fmod(double(f) / o.rate_hz + phase, period);
      if (x > o.window_s) x = period - x;
      vec3 p;
      if (interpolate(s, ch.marker, (start + x) * s.rate_hz, p)) {
        t.positions_mm[t.index(f, c)] = p + shift;
        t.valid[t.index(f, c)] = 1;
      }
    }
  }
  return out;
}

}  // namespace knotstream::bench
