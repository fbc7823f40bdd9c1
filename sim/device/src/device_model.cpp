#include "knotstream/sim/device_model.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "knotstream/packets/link_budget.hpp"

namespace knotstream::sim {

namespace kp = knotstream::packets;

namespace {

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Salts: one independent stream of draws per decision.
enum : std::uint64_t {
  k_salt_garbage = 1, k_salt_garbage_len, k_salt_garbage_bytes, k_salt_bitflip, k_salt_bit,
  k_salt_drop, k_salt_occlusion, k_salt_occ_markers, k_salt_stall, k_salt_lowq, k_salt_lowq_marker,
};

std::uint16_t clamp_rate(double hz) {
  if (!(hz > 0)) return 100;
  const double r = std::clamp(std::round(hz), double(kp::k_min_rate_hz), double(kp::k_max_rate_hz));
  return static_cast<std::uint16_t>(r);
}

}  // namespace

const char* fault_name(fault_kind k) {
  switch (k) {
    case fault_kind::garbage: return "garbage";
    case fault_kind::bitflip: return "bitflip";
    case fault_kind::drop: return "drop";
    case fault_kind::occlusion: return "occlusion";
    case fault_kind::stall: return "stall";
    case fault_kind::disconnect: return "disconnect";
    case fault_kind::low_quality: return "low_quality";
    case fault_kind::undelivered: return "undelivered";
  }
  return "unknown";
}

trajectory widen_recording(const trajectory& in, std::size_t markers) {
  trajectory out;
  out.rate_hz = in.rate_hz;
  out.first_frame = in.first_frame;
  out.original_units = in.original_units;
  const std::size_t n = in.marker_count();
  if (n == 0) return out;
  for (std::size_t k = 0; k < markers; ++k) out.labels.push_back(in.labels[k % n] + "_" + std::to_string(k / n));
  out.resize(in.frames);
  for (std::size_t f = 0; f < in.frames; ++f) {
    for (std::size_t k = 0; k < markers; ++k) {
      const std::size_t src = in.index(f, k % n), dst = out.index(f, k);
      out.positions_mm[dst] = in.positions_mm[src] + vec3{1000.0 * static_cast<double>(k / n), 0, 0};
      out.valid[dst] = in.valid[src];
    }
  }
  return out;
}

device_model::device_model(trajectory recording, device_config config, fault_config faults)
    : rec_(std::move(recording)), cfg_(std::move(config)), faults_(faults) {
  assert(rec_.frames > 0 && rec_.marker_count() > 0);
  identity_.serial = cfg_.serial;
  identity_.firmware = cfg_.firmware;
  identity_.frame_encoding = cfg_.frame_encoding;
  identity_.link_baud = cfg_.link_baud;
  const std::size_t n = std::min(rec_.marker_count(), kp::k_max_markers);
  identity_.labels.assign(rec_.labels.begin(), rec_.labels.begin() + static_cast<std::ptrdiff_t>(n));
  rate_hz_ = cfg_.rate_hz != 0 ? clamp_rate(cfg_.rate_hz) : clamp_rate(rec_.rate_hz);
  identity_.rate_hz = rate_hz_;
  next_counter_ = cfg_.counter_start;
  next_disconnect_s_ = faults_.disconnect_every_s;
  frame_.positions_mm.resize(n);
  frame_.status.resize(n);
  if (cfg_.autostart) streaming_ = true;
}

std::uint64_t device_model::draw(std::uint64_t counter, std::uint64_t salt) const {
  return splitmix(splitmix(faults_.seed ^ (salt * 0xD1B54A32D192ED03ull)) ^ counter);
}

double device_model::roll(std::uint64_t counter, std::uint64_t salt) const {
  return static_cast<double>(draw(counter, salt) >> 11) * 0x1.0p-53;
}

std::uint64_t device_model::next_due_us() const { return static_cast<std::uint64_t>(next_due_us_); }

void device_model::receive(std::span<const std::uint8_t> bytes, std::uint64_t now_us,
                           std::vector<std::uint8_t>& out) {
  commands_.feed(bytes);
  while (auto p = commands_.next()) handle(*p, now_us, out);
}

void device_model::handle(const kp::packet& p, std::uint64_t now_us, std::vector<std::uint8_t>& out) {
  ++counters_.commands;
  auto refuse = [&](kp::error_code code, std::string text) {
    ++counters_.command_errors;
    kp::append_error(out, p.seq, kp::error_reply{static_cast<std::uint8_t>(p.id), code, std::move(text)});
  };
  auto link_ok = [&](std::uint16_t rate) {
    return kp::check_link(cfg_.link_baud, identity_.labels.size(), cfg_.frame_encoding, rate);
  };
  switch (p.id) {
    case kp::msg_id::identify: {
      identity_.rate_hz = rate_hz_;
      if (!p.payload.empty()) return refuse(kp::error_code::bad_length, "identify takes no payload");
      kp::append_identify_reply(out, p.seq, identity_);
      return;
    }
    case kp::msg_id::start: {
      if (!p.payload.empty()) return refuse(kp::error_code::bad_length, "start takes no payload");
      if (ended_)
        return refuse(kp::error_code::not_ready, "the recording ended after " + std::to_string(rec_.frames) +
                                                     " frames and does not loop: nothing more to stream");
      if (auto ok = link_ok(rate_hz_); !ok) return refuse(kp::error_code::link_capacity, ok.err().message);
      if (!streaming_) {
        streaming_ = true;
        next_due_us_ = std::max(next_due_us_, static_cast<double>(now_us));
      }
      kp::append_ack(out, p.seq, p.id);
      return;
    }
    case kp::msg_id::stop: {
      if (!p.payload.empty()) return refuse(kp::error_code::bad_length, "stop takes no payload");
      streaming_ = false;
      kp::append_ack(out, p.seq, p.id);
      return;
    }
    case kp::msg_id::set_rate: {
      auto rate = kp::parse_set_rate(p.payload);
      if (!rate) return refuse(kp::error_code::bad_length, rate.err().message);
      if (*rate < kp::k_min_rate_hz || *rate > kp::k_max_rate_hz)
        return refuse(kp::error_code::out_of_range, "rate " + std::to_string(*rate) + " Hz is outside 60-1000 Hz");
      if (auto ok = link_ok(*rate); !ok) return refuse(kp::error_code::link_capacity, ok.err().message);
      rate_hz_ = *rate;
      identity_.rate_hz = rate_hz_;
      kp::append_ack(out, p.seq, p.id);
      return;
    }
    case kp::msg_id::status: {
      kp::device_status s;
      s.streaming = streaming_;
      s.rate_hz = rate_hz_;
      s.next_counter = static_cast<std::uint32_t>(next_counter_);
      s.device_time_us = now_us;
      s.frames_lost = static_cast<std::uint32_t>(counters_.drops);
      kp::append_status_reply(out, p.seq, s);
      return;
    }
    default:
      return refuse(kp::error_code::unknown_command, "not a command");
  }
}

void device_model::undelivered(std::span<const std::uint64_t> counters) {
  for (const std::uint64_t c : counters) {
    assert(counters_.frames_sent > 0);
    --counters_.frames_sent;
    ++counters_.frames_undelivered;
    log_.push_back({fault_kind::undelivered, c, 0, {}});
    const auto at = std::lower_bound(missing_.begin(), missing_.end(), c);
    if (at == missing_.end() || *at != c) missing_.insert(at, c);  // a bit-flipped one is there already
  }
}

void device_model::fill_frame(std::uint64_t counter) {
  const std::size_t n = frame_.positions_mm.size();  // the markers the device reports (≤ k_max_markers)
  frame_ = rec_.frame_at(static_cast<std::size_t>(index_ % rec_.frames));
  frame_.positions_mm.resize(n);
  frame_.status.resize(n);
  frame_.counter = counter;
  frame_.device_time_us = static_cast<std::uint64_t>(next_due_us_);
  if (occlusion_left_ > 0) {
    for (std::uint16_t m : occluded_) frame_.status[m] = marker_status::occluded;
    --occlusion_left_;
  }
}

emit_action device_model::emit_next(std::vector<std::uint8_t>& out) {
  assert(streaming_);
  emit_action action;
  const std::uint64_t counter = next_counter_++;
  const double period_us = 1e6 / rate_hz_;
  const bool faults_on =
      counters_.frames_generated >= faults_.fault_after && counters_.frames_generated < faults_.fault_before;
  ++counters_.frames_generated;
  ++streamed_frames_;
  streamed_s_ += period_us * 1e-6;
  const std::uint64_t due = static_cast<std::uint64_t>(next_due_us_);

  // The recording advances whatever happens to the frame, as a real device's cameras do.
  fill_frame(counter);
  auto advance = [&] {
    next_due_us_ += period_us;
    if (++index_ >= rec_.frames && !cfg_.loop) {
      streaming_ = false;
      ended_ = true;
    }
  };

  if (due < unplugged_until_us_) {
    ++counters_.frames_lost_unplugged;
    missing_.push_back(counter);
    advance();
    return action;
  }
  if (faults_on && faults_.disconnect_every_s > 0 && streamed_s_ >= next_disconnect_s_) {
    next_disconnect_s_ += faults_.disconnect_every_s;
    ++counters_.disconnects;
    log_.push_back({fault_kind::disconnect, counter, faults_.disconnect_ms, {}});
    unplugged_until_us_ = due + std::uint64_t(faults_.disconnect_ms) * 1000;
    ++counters_.frames_lost_unplugged;
    missing_.push_back(counter);
    action.disconnect_ms = faults_.disconnect_ms;
    advance();
    return action;
  }
  if (faults_on && roll(counter, k_salt_drop) < faults_.drop) {
    ++counters_.drops;
    log_.push_back({fault_kind::drop, counter, 0, {}});
    missing_.push_back(counter);
    advance();
    return action;
  }
  if (faults_on && occlusion_left_ == 0 && roll(counter, k_salt_occlusion) < faults_.occlusion) {
    const std::size_t n = frame_.positions_mm.size();
    const std::uint64_t d = draw(counter, k_salt_occ_markers);
    const std::size_t k = std::min<std::size_t>(1 + d % 4, n);
    occluded_.clear();
    for (std::size_t i = 0; occluded_.size() < k; ++i) {
      const auto m = static_cast<std::uint16_t>(splitmix(d + i) % n);
      if (std::find(occluded_.begin(), occluded_.end(), m) == occluded_.end()) occluded_.push_back(m);
    }
    std::sort(occluded_.begin(), occluded_.end());
    occlusion_left_ = faults_.occlusion_frames;
    ++counters_.occlusion_bursts;
    log_.push_back({fault_kind::occlusion, counter, faults_.occlusion_frames, occluded_});
    fill_frame(counter);  // apply the burst from this frame on
  }
  if (faults_on && roll(counter, k_salt_lowq) < faults_.low_quality) {
    // Flag the first visible marker at or after a random one.
    const std::size_t n = frame_.status.size();
    const std::size_t start = static_cast<std::size_t>(draw(counter, k_salt_lowq_marker) % n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t m = (start + i) % n;
      if (frame_.status[m] != marker_status::visible) continue;
      frame_.status[m] = marker_status::low_quality;
      ++counters_.low_quality;
      log_.push_back({fault_kind::low_quality, counter, 0, {static_cast<std::uint16_t>(m)}});
      break;
    }
  }
  if (faults_on && roll(counter, k_salt_garbage) < faults_.garbage) {
    const std::uint64_t len = 1 + draw(counter, k_salt_garbage_len) % 64;
    for (std::uint64_t i = 0; i < len; ++i) {
      auto b = static_cast<std::uint8_t>(splitmix(draw(counter, k_salt_garbage_bytes) + i));
      out.push_back(b == kp::k_sync0 ? std::uint8_t{0x00} : b);
    }
    counters_.garbage_bytes += len;
    log_.push_back({fault_kind::garbage, counter, len, {}});
  }
  packet_.clear();
  kp::append_frame(packet_, frame_, cfg_.frame_encoding);
  if (faults_on && roll(counter, k_salt_bitflip) < faults_.bitflip) {
    const std::size_t bits = (packet_.size() - kp::k_header_size) * 8;
    const std::size_t bit = kp::k_header_size * 8 + draw(counter, k_salt_bit) % bits;
    packet_[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    ++counters_.bitflips;
    log_.push_back({fault_kind::bitflip, counter, bit, {}});
    missing_.push_back(counter);
  }
  out.insert(out.end(), packet_.begin(), packet_.end());
  ++counters_.frames_sent;
  if (faults_on && roll(counter, k_salt_stall) < faults_.stall) {
    ++counters_.stalls;
    log_.push_back({fault_kind::stall, counter, faults_.stall_ms, {}});
    action.stall_ms = faults_.stall_ms;
  }
  advance();
  return action;
}

}  // namespace knotstream::sim
