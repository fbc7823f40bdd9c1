#pragma once
/// \file
/// The device protocol's constants and packet framing (docs/device.md §1–3). Pure; no I/O.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace knotstream::packets {

inline constexpr std::uint8_t k_sync0 = 0xA5;          ///< first sync byte
inline constexpr std::uint8_t k_sync1 = 0x5A;          ///< second sync byte
inline constexpr std::size_t k_header_size = 8;        ///< sync, id, seq, length, header CRC-16
inline constexpr std::size_t k_trailer_size = 4;       ///< CRC-32
inline constexpr std::size_t k_overhead = k_header_size + k_trailer_size;
inline constexpr std::size_t k_max_payload = 32768;    ///< largest payload a receiver accepts
inline constexpr std::size_t k_frame_header_size = 16; ///< counter, time, count, encoding, reserved
inline constexpr std::size_t k_max_markers = 1024;     ///< most markers one frame may carry
inline constexpr std::size_t k_max_label = 24;         ///< longest label in an identify reply
inline constexpr std::uint16_t k_min_rate_hz = 60;     ///< slowest rate set-rate accepts
inline constexpr std::uint16_t k_max_rate_hz = 1000;   ///< fastest rate set-rate accepts

/// Message ids. Serialised: values never renumbered.
enum class msg_id : std::uint8_t {
  frame = 0x01,
  identify = 0x10,
  start = 0x11,
  stop = 0x12,
  set_rate = 0x13,
  status = 0x14,
  ack = 0x20,
  error = 0x21,
  identify_reply = 0x22,
  status_reply = 0x23,
};

/// True for the ids of §3 (known to this version of the protocol).
[[nodiscard]] bool known_msg_id(std::uint8_t id);

/// Marker coordinate encodings of a frame. Serialised: values never renumbered.
enum class encoding : std::uint8_t {
  int32_centi_mm = 0,  ///< int32 in 0.01 mm + status: 13 bytes per marker
  float32_mm = 1,      ///< float32 in mm + status: 13 bytes per marker
  int24_centi_mm = 2,  ///< signed 24-bit in 0.01 mm + status: 10 bytes per marker
};

/// Bytes one marker takes in a frame of this encoding (0 for an unknown encoding).
[[nodiscard]] std::size_t marker_bytes(encoding e);
/// Whole packet size of a frame of n markers (packet overhead + frame header + markers).
[[nodiscard]] std::size_t frame_packet_size(std::size_t markers, encoding e);

/// Error codes of an error reply. Serialised: values never renumbered.
enum class error_code : std::uint8_t {
  unknown_command = 1,
  out_of_range = 2,
  bad_length = 3,
  link_capacity = 4,
  not_ready = 5,
};

/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF): the header check.
[[nodiscard]] std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes);
/// CRC-32 (IEEE 802.3, reflected): the packet check. `crc` continues a previous call.
[[nodiscard]] std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0);

/// Append one packet (header, payload, CRC) to `out`. The payload must be ≤ k_max_payload
/// (asserted: a caller bug).
void append_packet(std::vector<std::uint8_t>& out, msg_id id, std::uint8_t seq,
                   std::span<const std::uint8_t> payload);

}  // namespace knotstream::packets
