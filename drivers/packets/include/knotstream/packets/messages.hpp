#pragma once
/// \file
/// Payloads of the device protocol (docs/device.md §2–3): encoders that append whole packets and
/// parsers of payloads. Pure: bytes in, values out; never throws on bad data.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "knotstream/core/frame.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/packets/wire.hpp"

namespace knotstream::packets {

/// What identify answers.
struct identity {
  std::string model = "DVMC-8820";
  std::string serial;
  std::string firmware;
  encoding frame_encoding = encoding::int32_centi_mm;  ///< encoding of the frames it sends
  std::uint16_t rate_hz = 100;                         ///< current rate
  std::uint32_t link_baud = 0;                         ///< serial line rate; 0 = USB
  std::vector<std::string> labels;                     ///< one per marker (≤ 24 bytes each)
};

/// What status answers.
struct device_status {
  bool streaming = false;
  std::uint16_t rate_hz = 0;
  std::uint32_t next_counter = 0;      ///< counter the next frame will carry
  std::uint64_t device_time_us = 0;    ///< device clock now
  std::uint32_t frames_lost = 0;       ///< frames the device itself could not send
};

/// An error reply.
struct error_reply {
  std::uint8_t refused = 0;  ///< msg id of the refused command
  error_code code = error_code::unknown_command;
  std::string text;
};

/// The position a receiver gets for `mm` sent in encoding `e`: rounded to 0.01 mm for the integer
/// encodings, to float32 for float32; nullopt when the encoding cannot represent it (non-finite
/// or out of range), in which case the sample is sent as occluded.
[[nodiscard]] std::optional<double> representable(double mm, encoding e);

/// Append a frame packet. The wire counter is the low 32 bits of f.counter. Samples with status
/// occluded, or whose position is not representable, are sent as occluded. Returns how many
/// non-occluded samples had to be sent as occluded. Asserts (bug) that f has ≤ k_max_markers and
/// consistent vectors.
std::size_t append_frame(std::vector<std::uint8_t>& out, const frame& f, encoding e);

/// Parse a frame payload into `out` (reusing its storage). out.counter is the 32-bit wire counter;
/// host_time_ns is left untouched. Occluded samples get NaN positions.
result<void> parse_frame(std::span<const std::uint8_t> payload, frame& out);

/// Commands (host → device).
void append_command(std::vector<std::uint8_t>& out, msg_id command, std::uint8_t seq);
void append_set_rate(std::vector<std::uint8_t>& out, std::uint8_t seq, std::uint16_t rate_hz);
/// Parse the argument of set rate.
result<std::uint16_t> parse_set_rate(std::span<const std::uint8_t> payload);

/// Replies (device → host).
void append_ack(std::vector<std::uint8_t>& out, std::uint8_t seq, msg_id acked);
void append_error(std::vector<std::uint8_t>& out, std::uint8_t seq, const error_reply& e);
/// Labels longer than k_max_label and strings longer than 64 bytes are truncated.
void append_identify_reply(std::vector<std::uint8_t>& out, std::uint8_t seq, const identity& id);
void append_status_reply(std::vector<std::uint8_t>& out, std::uint8_t seq, const device_status& s);

result<std::uint8_t> parse_ack(std::span<const std::uint8_t> payload);
result<error_reply> parse_error(std::span<const std::uint8_t> payload);
result<identity> parse_identify_reply(std::span<const std::uint8_t> payload);
result<device_status> parse_status_reply(std::span<const std::uint8_t> payload);

/// Human name of an error code ("link capacity exceeded", ...).
[[nodiscard]] const char* describe(error_code code);

}  // namespace knotstream::packets
