#include "knotstream/protocol/encoder.hpp"

#include <type_traits>

#include "analog_coding.hpp"
#include "body_writer.hpp"
#include "bytes_io.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "validate.hpp"
#include "zstd_frame.hpp"

namespace knotstream::protocol {
namespace {

using detail::byte_writer;

void write_patterns(byte_writer& w, const std::vector<std::string>& patterns) {
  w.u16(static_cast<std::uint16_t>(patterns.size()));
  for (const auto& p : patterns) w.str8(p);
}

void write_proof(byte_writer& w, const bytes& proof) {
  w.u8(static_cast<std::uint8_t>(proof.size()));
  w.raw(proof);
}

void write_channel_table(byte_writer& w, const std::vector<channel_info>& channels) {
  std::size_t runs = 0;
  detail::for_each_channel_run(channels, [&runs](std::size_t, const channel_info&) { ++runs; });
  w.u16(static_cast<std::uint16_t>(runs));
  detail::for_each_channel_run(channels, [&w](std::size_t count, const channel_info& c) {
    w.u16(static_cast<std::uint16_t>(count));
    w.u8(static_cast<std::uint8_t>(c.kind));
    w.str8(c.unit);
    w.f64(c.error_bound);
    w.u8(static_cast<std::uint8_t>(c.scale_exponent));
  });
}

}  // namespace

// Body layouts of spec §4, field by field in wire order.
void detail::write_body_v1(byte_writer& w, const message& m) {
  std::visit(
      [&w](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, challenge>) {
          w.u16(v.min_version);
          w.u16(v.max_version);
          w.raw(v.session);
          w.raw(v.server_nonce);
          w.u8(v.auth_required ? 1 : 0);
          w.str8(v.server_name);
        } else if constexpr (std::is_same_v<T, hello>) {
          w.u16(v.min_version);
          w.u16(v.max_version);
          w.u32(v.capabilities);
          w.u8(static_cast<std::uint8_t>(v.client_role));
          w.str8(v.client_name);
          w.raw(v.client_nonce);
          write_proof(w, v.proof);
        } else if constexpr (std::is_same_v<T, welcome>) {
          w.u16(v.version);
          w.u32(v.capabilities);
          w.raw(v.session);
          w.u32(v.descriptor_epoch);
          w.i64(v.server_monotonic_ns);
          w.i64(v.server_utc_ns);
          write_proof(w, v.proof);
        } else if constexpr (std::is_same_v<T, subscribe>) {
          w.u8(static_cast<std::uint8_t>(v.delivery_class));
          write_patterns(w, v.patterns);
        } else if constexpr (std::is_same_v<T, resume>) {
          w.raw(v.session);
          w.u64(v.last_seq);
          w.u8(static_cast<std::uint8_t>(v.delivery_class));
          write_patterns(w, v.patterns);
        } else if constexpr (std::is_same_v<T, ping>) {
          w.u64(v.id);
          w.i64(v.origin_ns);
        } else if constexpr (std::is_same_v<T, pong>) {
          w.u64(v.id);
          w.i64(v.origin_ns);
          w.i64(v.receive_ns);
          w.i64(v.transmit_ns);
        } else if constexpr (std::is_same_v<T, heartbeat>) {
          w.u64(v.counter);
          w.u8(v.reply ? 1 : 0);
        } else if constexpr (std::is_same_v<T, error_record>) {
          w.u16(v.code);
          w.str16(v.message);
        } else if constexpr (std::is_same_v<T, end>) {
          w.u64(v.seq);
          w.u8(static_cast<std::uint8_t>(v.reason));
          w.u64(v.frames_in);
          w.u64(v.frames_dropped);
          w.u64(v.knot_records);
          w.u64(v.payload_bytes);
        } else if constexpr (std::is_same_v<T, stats_request> || std::is_same_v<T, sync_request>) {
          // empty body
        } else if constexpr (std::is_same_v<T, stats>) {
          w.u16(static_cast<std::uint16_t>(v.entries.size()));
          for (const auto& e : v.entries) {
            w.str8(e.name);
            w.f64(e.value);
          }
        } else if constexpr (std::is_same_v<T, descriptor>) {
          w.u64(v.seq);
          w.raw(v.session);
          w.u32(v.epoch);
          w.f64(v.rate_hz);
          w.u64(v.first_frame);
          w.f64(v.error_bound_mm);
          w.u8(static_cast<std::uint8_t>(v.position_units));
          w.str8(v.device_model);
          w.str8(v.device_serial);
          w.u16(static_cast<std::uint16_t>(v.labels.size()));
          for (const auto& l : v.labels) w.str8(l);
          if (v.position_units == units::per_channel) write_channel_table(w, v.channels);
          w.blob32(v.codec_descriptor);
        } else if constexpr (std::is_same_v<T, knots>) {
          w.u64(v.seq);
          w.u32(v.epoch);
          w.u64(v.frame_begin);
          w.u64(v.frame_end);
          w.blob32(v.payload);
        } else if constexpr (std::is_same_v<T, sync>) {
          w.u64(v.seq);
          w.u32(v.epoch);
          w.u64(v.frame);
          w.blob32(v.state);
        } else if constexpr (std::is_same_v<T, gap>) {
          w.u64(v.seq);
          w.u32(v.epoch);
          w.u16(v.channel);
          w.u64(v.frame_begin);
          w.u64(v.frame_end);
        } else if constexpr (std::is_same_v<T, drop>) {
          w.u64(v.seq);
          w.u64(v.frame_begin);
          w.u64(v.frame_end);
          w.u8(static_cast<std::uint8_t>(v.reason));
        } else if constexpr (std::is_same_v<T, skip>) {
          w.u64(v.seq_begin);
          w.u64(v.seq_end);
          w.u8(static_cast<std::uint8_t>(v.reason));
        } else if constexpr (std::is_same_v<T, time_sync>) {
          w.u64(v.seq);
          w.u64(v.device_frame);
          w.u64(v.device_time_us);
          w.i64(v.host_monotonic_ns);
          w.i64(v.utc_ns);
          w.u64(v.uncertainty_ns);
        } else if constexpr (std::is_same_v<T, device_event>) {
          w.u64(v.seq);
          w.u8(static_cast<std::uint8_t>(v.kind));
          w.u64(v.frame);
          w.str16(v.text);
        } else if constexpr (std::is_same_v<T, parameters>) {
          w.u64(v.seq);
          w.u8(v.format);
          w.u8(v.processor);
          w.u32(static_cast<std::uint32_t>(v.section.size()));
          w.blob32(detail::zstd_compress(v.section, detail::k_parameters_zstd_level));
        } else if constexpr (std::is_same_v<T, analog_setup>) {
          w.u64(v.seq);
          w.f64(v.rate_hz);
          w.u16(static_cast<std::uint16_t>(v.samples_per_frame));
          w.f64(v.general_scale);
          w.u16(static_cast<std::uint16_t>(v.channels.size()));
          for (const auto& c : v.channels) {
            w.str8(c.label);
            w.str8(c.description);
            w.str8(c.unit);
            w.f64(c.scale);
            w.f64(c.offset);
          }
        } else if constexpr (std::is_same_v<T, analog>) {
          const auto coded = detail::code_analog(v.stored, v.channel_count);
          w.u64(v.seq);
          w.u64(v.frame_begin);
          w.u32(static_cast<std::uint32_t>(v.frame_end - v.frame_begin));
          w.u16(v.channel_count);
          w.u8(static_cast<std::uint8_t>(coded.coding));
          w.u32(static_cast<std::uint32_t>(v.stored.size()));
          w.blob32(coded.frame);
        } else if constexpr (std::is_same_v<T, index>) {
          w.u32(static_cast<std::uint32_t>(v.entries.size()));
          for (const auto& e : v.entries) {
            w.u64(e.seq);
            w.u64(e.frame);
            w.u64(e.offset);
          }
        } else {
          static_assert(std::is_same_v<T, unknown_record>);
          w.raw(v.body);
        }
      },
      m);
}

namespace {

void write_header(std::vector<std::uint8_t>& out, std::uint16_t type, std::uint16_t flags,
                  std::uint32_t length) {
  byte_writer w(out);
  w.u16(type);
  w.u16(flags);
  w.u32(length);
}

void write_crc(std::vector<std::uint8_t>& out, std::size_t record_start) {
  const std::uint32_t c =
      crc32c(std::span<const std::uint8_t>(out.data() + record_start, out.size() - record_start));
  byte_writer(out).u32(c);
}

}  // namespace

void encode_preamble(std::vector<std::uint8_t>& out) {
  out.insert(out.end(), {0x4B, 0x4E, 0x53, 0x54});
  byte_writer w(out);
  w.u16(k_framing_version);
  w.u16(0);
}

result<void> encode(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags) {
  if (auto v = detail::validate_fields(m); !v) return v;
  const std::size_t start = out.size();
  write_header(out, static_cast<std::uint16_t>(type_of(m)), flags, 0);
  byte_writer w(out);
  detail::write_body_v1(w, m);
  const std::size_t body = out.size() - start - k_header_size;
  if (body > k_max_body_length) {
    out.resize(start);
    return make_error("record body longer than the 16 MiB limit");
  }
  // Patch the length now that the body is written (one pass, no size pre-computation).
  for (int i = 0; i < 4; ++i) out[start + 4 + std::size_t(i)] = static_cast<std::uint8_t>(body >> (8 * i));
  write_crc(out, start);
  return {};
}

result<void> encode_raw(std::uint16_t type, std::uint16_t flags, std::span<const std::uint8_t> body,
                        std::vector<std::uint8_t>& out) {
  if (body.size() > k_max_body_length) return make_error("record body longer than the 16 MiB limit");
  const std::size_t start = out.size();
  write_header(out, type, flags, static_cast<std::uint32_t>(body.size()));
  out.insert(out.end(), body.begin(), body.end());
  write_crc(out, start);
  return {};
}

result<std::vector<std::uint8_t>> encode_record(const message& m, std::uint16_t flags) {
  std::vector<std::uint8_t> out;
  if (auto r = encode(m, out, flags); !r) return r.err();
  return out;
}

}  // namespace knotstream::protocol
