#pragma once
// A generator of plausible sessions (descriptor, knot batches, sync points, gaps, drops, time
// records, skips, device events, END) for round-trip, recording and benchmark inputs.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol::test {

/// Deterministic session of `batches` KNOTS records over `channels` markers. Knot payloads are
/// random bytes of a size like a codec batch (roughly 6-40 bytes per channel).
inline std::vector<message> make_session(std::uint32_t seed, std::size_t batches, std::uint16_t channels,
                                         bool with_skips = true) {
  std::mt19937_64 rng(seed);
  auto uniform = [&rng](std::uint64_t lo, std::uint64_t hi) {
    return std::uniform_int_distribution<std::uint64_t>(lo, hi)(rng);
  };
  auto random_bytes = [&](std::size_t n) {
    bytes b(n);
    for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    return b;
  };
  std::vector<message> out;
  session_id sid{};
  for (auto& x : sid) x = static_cast<std::uint8_t>(rng());
  std::uint64_t seq = uniform(0, 1000);
  std::uint32_t epoch = 1;
  std::uint64_t frame = uniform(1, 100000);

  auto make_descriptor = [&]() {
    descriptor d;
    d.seq = seq++;
    d.session = sid;
    d.epoch = epoch;
    d.rate_hz = 100.0 + double(uniform(0, 200));
    d.first_frame = frame;
    d.error_bound_mm = 0.1 * double(uniform(1, 10));
    d.device_model = "Emulated OptiRig";
    d.device_serial = "SN" + std::to_string(uniform(1000, 9999));
    for (std::uint16_t c = 0; c < channels; ++c) d.labels.push_back("M" + std::to_string(c));
    d.codec_descriptor = random_bytes(uniform(8, 64));
    return d;
  };
  out.emplace_back(make_descriptor());
  out.emplace_back(time_sync{seq++, frame, frame * 10000, std::int64_t(uniform(0, 1ull << 40)),
                             1700000000000000000ll, uniform(0, 100000)});
  out.emplace_back(sync{seq++, epoch, frame, random_bytes(std::size_t(channels) * 48)});
  for (std::size_t b = 0; b < batches; ++b) {
    const std::uint64_t frames = uniform(0, 12);
    knots k{seq++, epoch, frame, frame + frames, random_bytes(std::size_t(uniform(6, 40)) * channels)};
    frame += frames;
    out.emplace_back(std::move(k));
    const auto roll = uniform(0, 99);
    if (roll < 3) {
      out.emplace_back(gap{seq++, epoch, std::uint16_t(uniform(0, channels - 1)), frame, frame + uniform(1, 50)});
    } else if (roll < 4) {
      out.emplace_back(drop{seq++, frame, frame + uniform(1, 5), drop_reason::counter_jump});
      frame += 5;
    } else if (roll < 6 && with_skips) {
      const std::uint64_t n = uniform(1, 20);
      out.emplace_back(skip{seq, seq + n, skip_reason::live_policy});
      seq += n;
    } else if (roll < 8) {
      out.emplace_back(sync{seq++, epoch, frame, random_bytes(std::size_t(channels) * 48)});
    } else if (roll < 9) {
      ++epoch;
      out.emplace_back(make_descriptor());
      out.emplace_back(sync{seq++, epoch, frame, random_bytes(std::size_t(channels) * 48)});
    } else if (roll < 10) {
      out.emplace_back(device_event{seq++, device_event_kind::disconnected, frame, "cable pulled"});
      out.emplace_back(device_event{seq++, device_event_kind::connected, frame, ""});
    }
  }
  out.emplace_back(end{seq++, end_reason::source_ended, frame, 3, batches, 12345});
  return out;
}

}  // namespace knotstream::protocol::test
