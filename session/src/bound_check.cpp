#include "knotstream/session/bound_check.hpp"

#include <algorithm>
#include <cmath>

namespace knotstream::session {

std::size_t bound_report::violations() const {
  std::size_t n = 0;
  for (const auto& g : groups) n += g.violations;
  return n;
}

std::vector<protocol::channel_info> channel_bounds(const protocol::descriptor& d) {
  if (!d.channels.empty()) return d.channels;
  protocol::channel_info marker;
  marker.error_bound = d.error_bound_mm;
  return std::vector<protocol::channel_info>(d.labels.size(), marker);
}

bound_report check_bounds(const trajectory& original, const trajectory& decoded,
                          std::span<const protocol::channel_info> channels) {
  bound_report r;
  std::vector<double> sum;
  const std::size_t n = original.marker_count();
  for (std::size_t m = 0; m < n; ++m) {
    const protocol::channel_info ch = m < channels.size() ? channels[m] : protocol::channel_info{};
    auto g = std::find_if(r.groups.begin(), r.groups.end(),
                          [&](const channel_group_error& e) { return e.kind == ch.kind && e.unit == ch.unit; });
    if (g == r.groups.end()) {
      r.groups.push_back(channel_group_error{ch.kind, ch.unit});
      sum.push_back(0);
      g = r.groups.end() - 1;
    }
    const auto gi = static_cast<std::size_t>(g - r.groups.begin());
    g->channels += 1;
    g->bound = std::max(g->bound, ch.error_bound);
    for (std::size_t f = 0; f < original.frames; ++f) {
      const std::size_t i = original.index(f, m);
      const bool ov = original.valid[i] != 0 && original.positions_mm[i].finite();
      const bool dv = f < decoded.frames && m < decoded.marker_count() && decoded.valid[decoded.index(f, m)] != 0;
      if (ov != dv) ++r.validity_mismatches;
      if (!ov) continue;
      ++g->samples;
      if (!dv) {
        ++g->violations;
        continue;
      }
      const double err = distance(original.positions_mm[i], decoded.positions_mm[decoded.index(f, m)]);
      if (!(err <= ch.error_bound)) ++g->violations;
      g->max = std::max(g->max, err);
      sum[gi] += err * err;
    }
  }
  for (std::size_t i = 0; i < r.groups.size(); ++i)
    r.groups[i].rms = r.groups[i].samples ? std::sqrt(sum[i] / double(r.groups[i].samples)) : 0.0;
  return r;
}

}  // namespace knotstream::session
