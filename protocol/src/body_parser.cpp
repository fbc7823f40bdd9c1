#include "knotstream/protocol/body_parser.hpp"

#include <string>

#include "analog_coding.hpp"
#include "bytes_io.hpp"
#include "validate.hpp"
#include "zstd_frame.hpp"

namespace knotstream::protocol {
namespace {

using detail::byte_reader;

// A field-level failure: remembers the first problem and where in the body it was.
struct parse_state {
  byte_reader r;
  std::string problem;
  std::size_t problem_at = 0;

  void fail(std::string what) {
    if (problem.empty()) {
      problem = std::move(what);
      problem_at = r.pos();
    }
  }
  bool ok() const { return problem.empty() && !r.failed(); }

  bool boolean() {
    const std::size_t at = r.pos();
    const std::uint8_t v = r.u8();
    if (v > 1 && problem.empty()) {
      problem = "boolean field is neither 0 nor 1";
      problem_at = at;
    }
    return v == 1;
  }
  void proof(bytes& out) {
    const std::uint8_t n = r.u8();
    if (n != 0 && n != k_proof_size) return fail("proof length must be 0 or 32");
    std::span<const std::uint8_t> s;
    if (r.take(n, s)) out.assign(s.begin(), s.end());
  }
  void patterns(std::vector<std::string>& out) {
    const std::uint16_t n = r.u16();
    if (n > k_max_patterns) return fail("too many channel patterns");
    // Each pattern takes at least its length byte: a count the body cannot hold is rejected
    // before reserving anything.
    if (n > r.remaining()) return fail("pattern count exceeds the body");
    out.reserve(n);
    for (std::uint16_t i = 0; i < n && !r.failed(); ++i) r.str8(out.emplace_back());
  }
  // The channel table of a DESCRIPTOR with units = 2 (§4.12.1): runs of equal channels.
  void channel_table(std::size_t channel_count, std::vector<channel_info>& out) {
    const std::uint16_t runs = r.u16();
    if (r.failed()) return;
    if (runs == 0) return fail("channel table has no runs");
    // A run covers at least one channel and takes at least 13 bytes.
    if (runs > channel_count || std::size_t(runs) * 13 > r.remaining())
      return fail("channel table run count exceeds the channels or the body");
    out.reserve(channel_count);
    for (std::uint16_t i = 0; i < runs && !r.failed(); ++i) {
      const std::uint16_t count = r.u16();
      channel_info c;
      c.kind = static_cast<channel_kind>(r.u8());
      r.str8(c.unit);
      c.error_bound = r.f64();
      c.scale_exponent = static_cast<std::int8_t>(r.u8());
      if (r.failed()) return;
      if (count == 0) return fail("channel table run of 0 channels");
      if (count > channel_count - out.size()) return fail("channel table runs exceed the channel count");
      out.insert(out.end(), count, c);
    }
    if (!r.failed() && out.size() != channel_count) fail("channel table runs do not cover every channel");
  }
  void text16(std::string& out) {
    const std::size_t at = r.pos();
    const std::uint16_t n = r.u16();
    if (n > k_max_text_length) {
      if (problem.empty()) {
        problem = "text longer than 1024 bytes";
        problem_at = at;
      }
      return;
    }
    std::span<const std::uint8_t> s;
    if (r.take(n, s)) out.assign(reinterpret_cast<const char*>(s.data()), s.size());
  }
};

template <class T>
void parse_fields(parse_state& p, T& v);

template <> void parse_fields(parse_state& p, challenge& v) {
  v.min_version = p.r.u16();
  v.max_version = p.r.u16();
  p.r.array(v.session);
  p.r.array(v.server_nonce);
  v.auth_required = p.boolean();
  p.r.str8(v.server_name);
}
template <> void parse_fields(parse_state& p, hello& v) {
  v.min_version = p.r.u16();
  v.max_version = p.r.u16();
  v.capabilities = p.r.u32();
  v.client_role = static_cast<role>(p.r.u8());
  p.r.str8(v.client_name);
  p.r.array(v.client_nonce);
  p.proof(v.proof);
}
template <> void parse_fields(parse_state& p, welcome& v) {
  v.version = p.r.u16();
  v.capabilities = p.r.u32();
  p.r.array(v.session);
  v.descriptor_epoch = p.r.u32();
  v.server_monotonic_ns = p.r.i64();
  v.server_utc_ns = p.r.i64();
  p.proof(v.proof);
}
template <> void parse_fields(parse_state& p, subscribe& v) {
  v.delivery_class = static_cast<delivery>(p.r.u8());
  p.patterns(v.patterns);
}
template <> void parse_fields(parse_state& p, resume& v) {
  p.r.array(v.session);
  v.last_seq = p.r.u64();
  v.delivery_class = static_cast<delivery>(p.r.u8());
  p.patterns(v.patterns);
}
template <> void parse_fields(parse_state& p, ping& v) {
  v.id = p.r.u64();
  v.origin_ns = p.r.i64();
}
template <> void parse_fields(parse_state& p, pong& v) {
  v.id = p.r.u64();
  v.origin_ns = p.r.i64();
  v.receive_ns = p.r.i64();
  v.transmit_ns = p.r.i64();
}
template <> void parse_fields(parse_state& p, heartbeat& v) {
  v.counter = p.r.u64();
  v.reply = p.boolean();
}
template <> void parse_fields(parse_state& p, error_record& v) {
  v.code = p.r.u16();
  p.text16(v.message);
}
template <> void parse_fields(parse_state& p, end& v) {
  v.seq = p.r.u64();
  v.reason = static_cast<end_reason>(p.r.u8());
  v.frames_in = p.r.u64();
  v.frames_dropped = p.r.u64();
  v.knot_records = p.r.u64();
  v.payload_bytes = p.r.u64();
}
template <> void parse_fields(parse_state&, stats_request&) {}
template <> void parse_fields(parse_state&, sync_request&) {}
template <> void parse_fields(parse_state& p, stats& v) {
  const std::uint16_t n = p.r.u16();
  if (n > k_max_stats_entries) return p.fail("too many stats entries");
  if (std::size_t(n) * 9 > p.r.remaining()) return p.fail("stats count exceeds the body");
  v.entries.reserve(n);
  for (std::uint16_t i = 0; i < n && !p.r.failed(); ++i) {
    auto& e = v.entries.emplace_back();
    p.r.str8(e.name);
    e.value = p.r.f64();
  }
}
template <> void parse_fields(parse_state& p, descriptor& v) {
  v.seq = p.r.u64();
  p.r.array(v.session);
  v.epoch = p.r.u32();
  v.rate_hz = p.r.f64();
  v.first_frame = p.r.u64();
  v.error_bound_mm = p.r.f64();
  v.position_units = static_cast<units>(p.r.u8());
  p.r.str8(v.device_model);
  p.r.str8(v.device_serial);
  const std::uint16_t n = p.r.u16();
  if (n > p.r.remaining()) return p.fail("channel count exceeds the body");
  v.labels.reserve(n);
  for (std::uint16_t i = 0; i < n && !p.r.failed(); ++i) p.r.str8(v.labels.emplace_back());
  if (v.position_units == units::per_channel) p.channel_table(v.labels.size(), v.channels);
  p.r.blob32(v.codec_descriptor);
}
template <> void parse_fields(parse_state& p, parameters& v) {
  v.seq = p.r.u64();
  v.format = p.r.u8();
  v.processor = p.r.u8();
  const std::uint32_t plain_size = p.r.u32();
  if (p.r.failed()) return;
  if (plain_size == 0 || plain_size > k_max_parameters_size) return p.fail("PARAMETERS size outside [1, 16 MiB]");
  std::span<const std::uint8_t> frame;
  if (!p.r.take(p.r.u32(), frame)) return;
  auto section = detail::zstd_decompress_exact(frame, plain_size, "PARAMETERS section");
  if (!section) return p.fail(section.err().message);
  v.section = std::move(*section);
}
template <> void parse_fields(parse_state& p, analog_setup& v) {
  v.seq = p.r.u64();
  v.rate_hz = p.r.f64();
  v.samples_per_frame = p.r.u16();
  v.general_scale = p.r.f64();
  const std::uint16_t n = p.r.u16();
  // Each channel takes at least 19 bytes (three empty strings, two doubles).
  if (std::size_t(n) * 19 > p.r.remaining()) return p.fail("analog channel count exceeds the body");
  v.channels.reserve(n);
  for (std::uint16_t i = 0; i < n && !p.r.failed(); ++i) {
    auto& c = v.channels.emplace_back();
    p.r.str8(c.label);
    p.r.str8(c.description);
    p.r.str8(c.unit);
    c.scale = p.r.f64();
    c.offset = p.r.f64();
  }
}
template <> void parse_fields(parse_state& p, analog& v) {
  v.seq = p.r.u64();
  v.frame_begin = p.r.u64();
  const std::uint32_t frames = p.r.u32();
  v.channel_count = p.r.u16();
  const std::uint8_t coding = p.r.u8();
  const std::uint32_t value_count = p.r.u32();
  std::span<const std::uint8_t> frame;
  if (!p.r.take(p.r.u32(), frame)) return;
  if (frames == 0) return p.fail("analog frame count 0");
  if (frames > UINT64_MAX - v.frame_begin) return p.fail("analog frame range overflows");
  v.frame_end = v.frame_begin + frames;
  auto got = detail::decode_analog(coding, frame, value_count, v.channel_count);
  if (!got) return p.fail(got.err().message);
  v.stored = std::move(*got);
}
template <> void parse_fields(parse_state& p, knots& v) {
  v.seq = p.r.u64();
  v.epoch = p.r.u32();
  v.frame_begin = p.r.u64();
  v.frame_end = p.r.u64();
  p.r.blob32(v.payload);
}
template <> void parse_fields(parse_state& p, sync& v) {
  v.seq = p.r.u64();
  v.epoch = p.r.u32();
  v.frame = p.r.u64();
  p.r.blob32(v.state);
}
template <> void parse_fields(parse_state& p, gap& v) {
  v.seq = p.r.u64();
  v.epoch = p.r.u32();
  v.channel = p.r.u16();
  v.frame_begin = p.r.u64();
  v.frame_end = p.r.u64();
}
template <> void parse_fields(parse_state& p, drop& v) {
  v.seq = p.r.u64();
  v.frame_begin = p.r.u64();
  v.frame_end = p.r.u64();
  v.reason = static_cast<drop_reason>(p.r.u8());
}
template <> void parse_fields(parse_state& p, skip& v) {
  v.seq_begin = p.r.u64();
  v.seq_end = p.r.u64();
  v.reason = static_cast<skip_reason>(p.r.u8());
}
template <> void parse_fields(parse_state& p, time_sync& v) {
  v.seq = p.r.u64();
  v.device_frame = p.r.u64();
  v.device_time_us = p.r.u64();
  v.host_monotonic_ns = p.r.i64();
  v.utc_ns = p.r.i64();
  v.uncertainty_ns = p.r.u64();
}
template <> void parse_fields(parse_state& p, device_event& v) {
  v.seq = p.r.u64();
  v.kind = static_cast<device_event_kind>(p.r.u8());
  v.frame = p.r.u64();
  p.text16(v.text);
}
template <> void parse_fields(parse_state& p, index& v) {
  const std::uint32_t n = p.r.u32();
  if (std::uint64_t(n) * 24 != p.r.remaining()) return p.fail("index count does not match the body");
  v.entries.resize(n);
  for (auto& e : v.entries) {
    e.seq = p.r.u64();
    e.frame = p.r.u64();
    e.offset = p.r.u64();
  }
}

template <class T>
result<message> parse_as(std::span<const std::uint8_t> body) {
  parse_state p{byte_reader(body), {}, 0};
  T v{};
  parse_fields(p, v);
  if (!p.problem.empty()) return make_error(p.problem, p.problem_at);
  if (p.r.failed()) return make_error("record body too short for its fields", body.size());
  if (!p.r.at_end()) return make_error("bytes left over after the last field", p.r.pos());
  message m(std::move(v));
  if (auto ok = detail::validate_fields(m); !ok) return make_error(ok.err().message, 0);
  return m;
}

}  // namespace

result<message> parse_body(std::uint16_t type, std::span<const std::uint8_t> body) {
  switch (static_cast<record_type>(type)) {
    case record_type::challenge: return parse_as<challenge>(body);
    case record_type::hello: return parse_as<hello>(body);
    case record_type::welcome: return parse_as<welcome>(body);
    case record_type::subscribe: return parse_as<subscribe>(body);
    case record_type::resume: return parse_as<resume>(body);
    case record_type::ping: return parse_as<ping>(body);
    case record_type::pong: return parse_as<pong>(body);
    case record_type::heartbeat: return parse_as<heartbeat>(body);
    case record_type::error: return parse_as<error_record>(body);
    case record_type::end: return parse_as<end>(body);
    case record_type::stats_request: return parse_as<stats_request>(body);
    case record_type::stats: return parse_as<stats>(body);
    case record_type::sync_request: return parse_as<sync_request>(body);
    case record_type::descriptor: return parse_as<descriptor>(body);
    case record_type::knots: return parse_as<knots>(body);
    case record_type::sync: return parse_as<sync>(body);
    case record_type::gap: return parse_as<gap>(body);
    case record_type::drop: return parse_as<drop>(body);
    case record_type::skip: return parse_as<skip>(body);
    case record_type::time: return parse_as<time_sync>(body);
    case record_type::device_event: return parse_as<device_event>(body);
    case record_type::parameters: return parse_as<parameters>(body);
    case record_type::analog_setup: return parse_as<analog_setup>(body);
    case record_type::analog: return parse_as<analog>(body);
    case record_type::index: return parse_as<index>(body);
  }
  return message(unknown_record{type, bytes(body.begin(), body.end())});
}

}  // namespace knotstream::protocol
