#include "knotstream/session/trial_records.hpp"

#include <algorithm>
#include <limits>
#include <string>

namespace knotstream::session {
namespace {
// The most analog numbers a trajectory is given (1 GiB of floats): a hostile frame range is
// refused before allocating.
constexpr std::uint64_t k_max_analog_values = std::uint64_t{1} << 28;
}  // namespace

void trial_records::on_record(const protocol::record& r) {
  if (const auto* p = std::get_if<protocol::parameters>(&r.body)) {
    if (!parameters_) parameters_ = *p;
  } else if (const auto* s = std::get_if<protocol::analog_setup>(&r.body)) {
    if (!setup_) setup_ = *s;
  } else if (const auto* a = std::get_if<protocol::analog>(&r.body)) {
    analog_values_ += a->stored.size();
    analog_.push_back(*a);
  }
}

result<void> trial_records::apply(const protocol::descriptor& d, trajectory& t) const {
  t.kinds.clear();
  t.units.clear();
  if (d.channels.size() == t.labels.size()) {
    for (const auto& ch : d.channels) {
      t.kinds.push_back(ch.kind);
      t.units.push_back(ch.unit);
    }
  }
  if (parameters_) t.parameters = source_parameters{parameters_->format, parameters_->processor, parameters_->section};
  if (!setup_ || setup_->channels.empty()) return {};
  auto& a = t.analog;
  a = analog_set{};
  a.rate_hz = setup_->rate_hz;
  a.samples_per_frame = setup_->samples_per_frame;
  a.general_scale = setup_->general_scale;
  for (const auto& ch : setup_->channels) {
    a.labels.push_back(ch.label);
    a.descriptions.push_back(ch.description);
    a.units.push_back(ch.unit);
    a.scale.push_back(ch.scale);
    a.offset.push_back(ch.offset);
  }
  const std::uint64_t per_frame = std::uint64_t(a.samples_per_frame) * a.channel_count();
  const std::uint64_t rows = t.frames;
  if (rows > k_max_analog_values / per_frame)
    return make_error("the analog data spans " + std::to_string(rows) + " frames of " + std::to_string(per_frame) +
                      " numbers: too large to hold");
  a.stored.assign(static_cast<std::size_t>(rows * per_frame), std::numeric_limits<float>::quiet_NaN());
  const auto first = static_cast<std::uint64_t>(std::max<std::int64_t>(0, t.first_frame));
  for (const auto& r : analog_) {
    // The session rules (spec §6) held when the file was read: sizes match the setup.
    if (r.frame_begin < first || r.stored.size() != (r.frame_end - r.frame_begin) * per_frame) continue;
    const std::uint64_t from = r.frame_begin - first;
    if (from >= rows) continue;
    const std::uint64_t n = std::min(r.frame_end - r.frame_begin, rows - from) * per_frame;
    std::copy_n(r.stored.begin(), static_cast<std::ptrdiff_t>(n), a.stored.begin() + static_cast<std::ptrdiff_t>(from * per_frame));
  }
  return {};
}

}  // namespace knotstream::session
