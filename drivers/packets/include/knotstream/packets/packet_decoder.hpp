#pragma once
/// \file
/// packet_decoder: incremental byte → packet decoder with resynchronisation (docs/device.md §1).
/// Pure: no I/O, no clock; not thread-safe (one owner).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "knotstream/packets/wire.hpp"

namespace knotstream::packets {

/// A packet whose header and CRC checked. `payload` points into the decoder's buffer and stays
/// valid until the next call of feed(), next() or discard_partial().
struct packet {
  msg_id id = msg_id::frame;
  std::uint8_t seq = 0;
  std::span<const std::uint8_t> payload;
};

/// Counters of what the decoder saw. Every byte fed ends up in exactly one of: a good packet,
/// bytes_skipped, bytes_rejected, bytes_discarded, or still buffered.
struct packet_stats {
  std::uint64_t bytes_in = 0;          ///< bytes fed
  std::uint64_t bytes_skipped = 0;     ///< bytes outside any packet (garbage, bad headers)
  std::uint64_t bytes_rejected = 0;    ///< bytes of packets that failed the CRC-32
  std::uint64_t bytes_discarded = 0;   ///< partial packet dropped by discard_partial()
  std::uint64_t header_errors = 0;     ///< sync words whose header CRC or length was wrong
  std::uint64_t crc_failures = 0;      ///< packets with a good header and a bad CRC-32
  std::uint64_t packets = 0;           ///< good packets (known ids)
  std::uint64_t unknown_messages = 0;  ///< good packets with an unknown id (ignored)
};

/// Incremental decoder over arbitrary chunks: feed bytes, then call next() until it returns
/// nullopt. Buffers at most one incomplete packet beyond what was fed but not yet read.
class packet_decoder {
 public:
  /// Append bytes (any chunking). Invalidates the payload of the last packet returned.
  void feed(std::span<const std::uint8_t> bytes);
  /// The next good packet, or nullopt when more bytes are needed.
  std::optional<packet> next();
  /// Forget a partial packet (after a reconnect the old stream's tail must not join the new
  /// stream). Counted in bytes_discarded.
  void discard_partial();
  /// Bytes fed but not yet decoded.
  [[nodiscard]] std::size_t buffered() const { return buf_.size() - pos_; }
  [[nodiscard]] const packet_stats& stats() const { return stats_; }

 private:
  std::vector<std::uint8_t> buf_;
  std::size_t pos_ = 0;
  packet_stats stats_;
};

}  // namespace knotstream::packets
