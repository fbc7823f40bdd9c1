#include "knotstream/packets/messages.hpp"

#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>

namespace knotstream::packets {

namespace {

constexpr std::size_t k_max_string = 64;
constexpr double k_int24_max = 8388607.0;   // 2^23 - 1
constexpr double k_int32_max = 2147483647.0;

void put_u8(std::vector<std::uint8_t>& out, std::uint8_t v) { out.push_back(v); }
void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_str(std::vector<std::uint8_t>& out, const std::string& s, std::size_t max) {
  const std::size_t n = s.size() < max ? s.size() : max;
  out.push_back(static_cast<std::uint8_t>(n));
  out.insert(out.end(), s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n));
}

std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
         (std::uint32_t(p[3]) << 24);
}
std::uint64_t get_u64(const std::uint8_t* p) {
  return std::uint64_t(get_u32(p)) | (std::uint64_t(get_u32(p + 4)) << 32);
}

/// Sequential reader over a payload; any overrun sets failed.
struct reader {
  std::span<const std::uint8_t> bytes;
  std::size_t pos = 0;
  bool failed = false;

  const std::uint8_t* take(std::size_t n) {
    if (failed || bytes.size() - pos < n) {
      failed = true;
      return nullptr;
    }
    const std::uint8_t* p = bytes.data() + pos;
    pos += n;
    return p;
  }
  std::uint8_t u8() { const auto* p = take(1); return p ? p[0] : 0; }
  std::uint16_t u16() { const auto* p = take(2); return p ? get_u16(p) : 0; }
  std::uint32_t u32() { const auto* p = take(4); return p ? get_u32(p) : 0; }
  std::uint64_t u64() { const auto* p = take(8); return p ? get_u64(p) : 0; }
  std::string str() {
    const std::uint8_t n = u8();
    const auto* p = take(n);
    return p ? std::string(reinterpret_cast<const char*>(p), n) : std::string();
  }
};

bool valid_encoding(std::uint8_t e) { return e <= 2; }

std::int32_t to_centi(double mm) { return static_cast<std::int32_t>(std::llround(mm * 100.0)); }

}  // namespace

std::optional<double> representable(double mm, encoding e) {
  if (!std::isfinite(mm)) return std::nullopt;
  switch (e) {
    case encoding::float32_mm: {
      const float f = static_cast<float>(mm);
      if (!std::isfinite(f)) return std::nullopt;
      return static_cast<double>(f);
    }
    case encoding::int32_centi_mm:
    case encoding::int24_centi_mm: {
      const double limit = e == encoding::int24_centi_mm ? k_int24_max : k_int32_max;
      const double c = std::round(mm * 100.0);
      if (c > limit || c < -limit) return std::nullopt;
      return static_cast<double>(to_centi(mm)) / 100.0;
    }
  }
  return std::nullopt;
}

std::size_t append_frame(std::vector<std::uint8_t>& out, const frame& f, encoding e) {
  const std::size_t n = f.positions_mm.size();
  assert(n <= k_max_markers && f.status.size() == n);
  const std::size_t mb = marker_bytes(e);
  std::vector<std::uint8_t> payload;
  payload.reserve(k_frame_header_size + n * mb);
  put_u32(payload, static_cast<std::uint32_t>(f.counter & 0xFFFFFFFFu));
  put_u64(payload, f.device_time_us);
  put_u16(payload, static_cast<std::uint16_t>(n));
  put_u8(payload, static_cast<std::uint8_t>(e));
  put_u8(payload, 0);
  std::size_t unrepresentable = 0;
  for (std::size_t m = 0; m < n; ++m) {
    marker_status st = f.status[m];
    const vec3 p = f.positions_mm[m];
    if (st != marker_status::occluded &&
        (!representable(p.x, e) || !representable(p.y, e) || !representable(p.z, e))) {
      st = marker_status::occluded;
      ++unrepresentable;
    }
    const bool occ = st == marker_status::occluded;
    const double c[3] = {p.x, p.y, p.z};
    for (double v : c) {
      switch (e) {
        case encoding::int32_centi_mm:
          put_u32(payload, occ ? 0u : static_cast<std::uint32_t>(to_centi(v)));
          break;
        case encoding::float32_mm:
          put_u32(payload, occ ? 0u : std::bit_cast<std::uint32_t>(static_cast<float>(v)));
          break;
        case encoding::int24_centi_mm: {
          const auto u = occ ? 0u : static_cast<std::uint32_t>(to_centi(v));
          for (int i = 0; i < 3; ++i) payload.push_back(static_cast<std::uint8_t>(u >> (8 * i)));
          break;
        }
      }
    }
    put_u8(payload, static_cast<std::uint8_t>(st));
  }
  append_packet(out, msg_id::frame, 0, payload);
  return unrepresentable;
}

result<void> parse_frame(std::span<const std::uint8_t> payload, frame& out) {
  if (payload.size() < k_frame_header_size) return make_error("frame payload shorter than its header", 0);
  const std::uint8_t* p = payload.data();
  const std::size_t n = get_u16(p + 12);
  if (!valid_encoding(p[14])) return make_error("unknown frame encoding", 14);
  const auto e = static_cast<encoding>(p[14]);
  if (n > k_max_markers) return make_error("frame marker count above 1024", 12);
  const std::size_t mb = marker_bytes(e);
  if (payload.size() != k_frame_header_size + n * mb) return make_error("frame length does not match its marker count", 4);
  out.counter = get_u32(p);
  out.device_time_us = get_u64(p + 4);
  out.positions_mm.resize(n);
  out.status.resize(n);
  const std::uint8_t* q = p + k_frame_header_size;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t m = 0; m < n; ++m, q += mb) {
    const std::uint8_t st = q[mb - 1];
    if (st > 2) return make_error("unknown marker status", k_frame_header_size + m * mb + mb - 1);
    out.status[m] = static_cast<marker_status>(st);
    if (st == 0) {
      out.positions_mm[m] = vec3{nan, nan, nan};
      continue;
    }
    double c[3];
    for (int k = 0; k < 3; ++k) {
      switch (e) {
        case encoding::int32_centi_mm:
          c[k] = static_cast<double>(static_cast<std::int32_t>(get_u32(q + 4 * k))) / 100.0;
          break;
        case encoding::float32_mm:
          c[k] = static_cast<double>(std::bit_cast<float>(get_u32(q + 4 * k)));
          break;
        case encoding::int24_centi_mm: {
          const std::uint8_t* r = q + 3 * k;
          std::uint32_t u = std::uint32_t(r[0]) | (std::uint32_t(r[1]) << 8) | (std::uint32_t(r[2]) << 16);
          if (u & 0x800000u) u |= 0xFF000000u;  // sign-extend
          c[k] = static_cast<double>(static_cast<std::int32_t>(u)) / 100.0;
          break;
        }
      }
    }
    out.positions_mm[m] = vec3{c[0], c[1], c[2]};
  }
  return {};
}

void append_command(std::vector<std::uint8_t>& out, msg_id command, std::uint8_t seq) {
  append_packet(out, command, seq, {});
}

void append_set_rate(std::vector<std::uint8_t>& out, std::uint8_t seq, std::uint16_t rate_hz) {
  std::vector<std::uint8_t> payload;
  put_u16(payload, rate_hz);
  append_packet(out, msg_id::set_rate, seq, payload);
}

result<std::uint16_t> parse_set_rate(std::span<const std::uint8_t> payload) {
  if (payload.size() != 2) return make_error("set-rate payload is not 2 bytes");
  return get_u16(payload.data());
}

void append_ack(std::vector<std::uint8_t>& out, std::uint8_t seq, msg_id acked) {
  const std::uint8_t b = static_cast<std::uint8_t>(acked);
  append_packet(out, msg_id::ack, seq, std::span(&b, 1));
}

void append_error(std::vector<std::uint8_t>& out, std::uint8_t seq, const error_reply& e) {
  std::vector<std::uint8_t> payload{e.refused, static_cast<std::uint8_t>(e.code)};
  const std::size_t n = e.text.size() < 1024 ? e.text.size() : 1024;
  payload.insert(payload.end(), e.text.begin(), e.text.begin() + static_cast<std::ptrdiff_t>(n));
  append_packet(out, msg_id::error, seq, payload);
}

void append_identify_reply(std::vector<std::uint8_t>& out, std::uint8_t seq, const identity& id) {
  std::vector<std::uint8_t> payload;
  put_str(payload, id.model, k_max_string);
  put_str(payload, id.serial, k_max_string);
  put_str(payload, id.firmware, k_max_string);
  put_u8(payload, static_cast<std::uint8_t>(id.frame_encoding));
  put_u16(payload, id.rate_hz);
  put_u32(payload, id.link_baud);
  const std::size_t n = id.labels.size() < k_max_markers ? id.labels.size() : k_max_markers;
  put_u16(payload, static_cast<std::uint16_t>(n));
  for (std::size_t i = 0; i < n; ++i) put_str(payload, id.labels[i], k_max_label);
  append_packet(out, msg_id::identify_reply, seq, payload);
}

void append_status_reply(std::vector<std::uint8_t>& out, std::uint8_t seq, const device_status& s) {
  std::vector<std::uint8_t> payload;
  put_u8(payload, s.streaming ? 1 : 0);
  put_u16(payload, s.rate_hz);
  put_u32(payload, s.next_counter);
  put_u64(payload, s.device_time_us);
  put_u32(payload, s.frames_lost);
  append_packet(out, msg_id::status_reply, seq, payload);
}

result<std::uint8_t> parse_ack(std::span<const std::uint8_t> payload) {
  if (payload.size() != 1) return make_error("ack payload is not 1 byte");
  return payload[0];
}

result<error_reply> parse_error(std::span<const std::uint8_t> payload) {
  if (payload.size() < 2) return make_error("error reply shorter than 2 bytes");
  error_reply e;
  e.refused = payload[0];
  e.code = static_cast<error_code>(payload[1]);
  e.text.assign(reinterpret_cast<const char*>(payload.data() + 2), payload.size() - 2);
  return e;
}

result<identity> parse_identify_reply(std::span<const std::uint8_t> payload) {
  reader r{payload};
  identity id;
  id.model = r.str();
  id.serial = r.str();
  id.firmware = r.str();
  const std::uint8_t enc = r.u8();
  id.rate_hz = r.u16();
  id.link_baud = r.u32();
  const std::uint16_t n = r.u16();
  if (r.failed) return make_error("identify reply truncated", r.pos);
  if (!valid_encoding(enc)) return make_error("identify reply names an unknown encoding");
  if (n > k_max_markers) return make_error("identify reply lists more than 1024 markers");
  id.frame_encoding = static_cast<encoding>(enc);
  id.labels.reserve(n);
  for (std::size_t i = 0; i < n; ++i) id.labels.push_back(r.str());
  if (r.failed) return make_error("identify reply truncated in its labels", r.pos);
  if (r.pos != payload.size()) return make_error("identify reply has trailing bytes", r.pos);
  return id;
}

result<device_status> parse_status_reply(std::span<const std::uint8_t> payload) {
  if (payload.size() != 19) return make_error("status reply is not 19 bytes");
  reader r{payload};
  device_status s;
  s.streaming = r.u8() != 0;
  s.rate_hz = r.u16();
  s.next_counter = r.u32();
  s.device_time_us = r.u64();
  s.frames_lost = r.u32();
  return s;
}

const char* describe(error_code code) {
  switch (code) {
    case error_code::unknown_command: return "unknown command";
    case error_code::out_of_range: return "argument out of range";
    case error_code::bad_length: return "bad payload length";
    case error_code::link_capacity: return "link capacity exceeded";
    case error_code::not_ready: return "not ready";
  }
  return "unknown error code";
}

}  // namespace knotstream::packets
