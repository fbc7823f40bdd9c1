#pragma once
// A generator of plausible sessions (descriptor, knot batches, sync points, gaps, drops, time
// records, skips, device events, END) for round-trip, recording and benchmark inputs, and one
// with a channel table and the PARAMETERS, ANALOG_SETUP and ANALOG records.

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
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

// ---- a session with a channel table and analog channels (§4.12.1, §4.21-4.23) ----

constexpr std::uint64_t k_first_frame = 500;

// Markers, then joint angles and moments with their own units and bounds, as a Vicon C3D's
// POINT:ANGLES and POINT:MOMENTS arrive.
inline descriptor table_descriptor(std::uint64_t seq = 10) {
  descriptor d;
  d.seq = seq;
  d.session = session_id{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = k_first_frame;
  d.error_bound_mm = 0.5;
  d.position_units = units::per_channel;
  d.device_model = "Vicon Nexus";
  d.device_serial = "c3d";
  d.labels = {"LASI", "RASI", "LPSI", "LKneeAngles", "RKneeAngles", "LKneeMoment", "RHipPower"};
  const channel_info mm{channel_kind::marker, "mm", 0.5, 0};
  const channel_info deg{channel_kind::angle, "deg", 0.01, 6};
  const channel_info nmm{channel_kind::moment, "Nmm/kg", 0.1, 3};
  d.channels = {mm, mm, mm, deg, deg, nmm, channel_info{static_cast<channel_kind>(200), "W/kg", 0, -64}};
  d.codec_descriptor = {3, 0, 1, 2};
  return d;
}

inline parameters make_parameters(std::uint64_t seq) {
  parameters p;
  p.seq = seq;
  p.processor = 84;
  // A parameter section's shape: a 4-byte header, then named groups and parameters.
  std::mt19937 rng(7);
  for (int block = 0; block < 3; ++block) {
    for (const char* name : {"POINT", "ANALOG", "USED", "LABELS", "DESCRIPTIONS", "RATE", "SCALE"}) {
      p.section.insert(p.section.end(), name, name + std::strlen(name));
      for (int i = 0; i < 20; ++i) p.section.push_back(static_cast<std::uint8_t>(rng() % 7));
    }
  }
  return p;
}

inline analog_setup make_setup(std::uint64_t seq, std::uint16_t channels = 3, std::uint32_t samples_per_frame = 10) {
  analog_setup s;
  s.seq = seq;
  s.rate_hz = 1000;
  s.samples_per_frame = samples_per_frame;
  s.general_scale = 0.5;
  for (std::uint16_t c = 0; c < channels; ++c)
    s.channels.push_back({"Force.Fz" + std::to_string(c), "Force plate " + std::to_string(c), "N", 0.25 * (c + 1),
                          c == 0 ? 2048.0 : 0.0});
  return s;
}

// Numbers like a C3D's analog words: int16 ADC counts of a slow signal with noise.
inline std::vector<float> adc_values(std::size_t samples, std::size_t channels, std::uint32_t seed, int offset = 0) {
  std::mt19937 rng(seed);
  std::vector<float> v;
  for (std::size_t s = 0; s < samples; ++s)
    for (std::size_t c = 0; c < channels; ++c)
      v.push_back(float(offset + std::lround(2000 * std::sin(0.01 * double(s) + double(c)) +
                                             std::uniform_int_distribution<int>(-3, 3)(rng))));
  return v;
}

inline analog make_analog(std::uint64_t seq, std::uint64_t begin, std::uint64_t frames, std::vector<float> stored,
                   std::uint16_t channels) {
  analog a;
  a.seq = seq;
  a.frame_begin = begin;
  a.frame_end = begin + frames;
  a.stored = std::move(stored);
  a.channel_count = channels;
  return a;
}

// A session with every new record: DESCRIPTOR with a channel table, PARAMETERS, ANALOG_SETUP,
// ANALOG in three codings, a KNOTS in between, END.
inline std::vector<message> analog_session() {
  std::vector<message> s;
  std::uint64_t seq = 10;
  s.emplace_back(table_descriptor(seq++));
  s.emplace_back(make_parameters(seq++));
  s.emplace_back(make_setup(seq++));
  s.emplace_back(make_analog(seq++, k_first_frame, 20, adc_values(200, 3, 1), 3));
  s.emplace_back(knots{seq++, 1, k_first_frame, k_first_frame + 40, {1, 2, 3, 4}});
  s.emplace_back(make_analog(seq++, k_first_frame + 20, 10, adc_values(100, 3, 2, 40000), 3));
  std::vector<float> floats = adc_values(100, 3, 3);
  for (auto& f : floats) f *= 0.001f;
  floats[5] = std::bit_cast<float>(0x7FC01234u);  // a NaN with a payload
  floats[6] = -0.0f;
  floats[7] = std::numeric_limits<float>::infinity();
  floats[8] = std::numeric_limits<float>::denorm_min();
  s.emplace_back(make_analog(seq++, k_first_frame + 35, 10, floats, 3));
  s.emplace_back(end{seq++, end_reason::source_ended, 45, 0, 1, 4});
  return s;
}

}  // namespace knotstream::protocol::test
