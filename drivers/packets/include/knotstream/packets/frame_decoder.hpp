#pragma once
/// \file
/// frame_decoder: bytes → frames, dropped-frame ranges and replies, with the frame counter
/// unwrapped to 64 bits (docs/device.md §2 "Counter rules"). Pure; not thread-safe (one owner).

#include <cstdint>
#include <span>

#include "knotstream/core/frame.hpp"
#include "knotstream/packets/packet_decoder.hpp"

namespace knotstream::packets {

/// Frames that never arrived: counters first … first + count − 1 (unwrapped).
struct dropped_range {
  std::uint64_t first = 0;
  std::uint64_t count = 0;
  friend bool operator==(const dropped_range&, const dropped_range&) = default;
};

/// Counters of the stream: the packet layer's plus the frame layer's.
struct stream_stats {
  packet_stats packets;
  std::uint64_t frames = 0;            ///< frames handed on
  std::uint64_t frames_dropped = 0;    ///< sum of the dropped ranges
  std::uint64_t dropped_ranges = 0;    ///< number of dropped ranges
  std::uint64_t duplicate_frames = 0;  ///< same counter twice (dropped)
  std::uint64_t counter_resets = 0;    ///< counter went backwards
  std::uint64_t counter_wraps = 0;     ///< 32-bit counter crossed 0xFFFFFFFF → 0
  std::uint64_t malformed_frames = 0;  ///< frame packets with a bad payload (dropped)
  std::uint64_t replies = 0;           ///< non-frame packets handed on
};

/// Receives what the decoder finds, in stream order. A dropped range is reported just before the
/// frame that revealed it.
class stream_handler {
 public:
  virtual ~stream_handler() = default;
  /// A frame; counter unwrapped, host_time_ns as given to feed(). May be moved from.
  virtual void on_frame(frame& f) = 0;
  virtual void on_dropped(const dropped_range& range) = 0;
  /// A reply (ack, error, identify, status) or any other non-frame packet.
  virtual void on_reply(const packet& p) = 0;
};

class frame_decoder {
 public:
  /// Decode `bytes` (any chunking) and hand everything complete to `handler`. `host_time_ns` is
  /// stamped on every frame completed by these bytes (the caller's receive time).
  void feed(std::span<const std::uint8_t> bytes, stream_handler& handler, std::int64_t host_time_ns = 0);
  /// After a reconnect: drop a partial packet but keep the counter, so the gap becomes a dropped
  /// range when frames resume.
  void reconnected() { packets_.discard_partial(); }
  /// Counters so far (copied: packet layer merged in).
  [[nodiscard]] stream_stats stats() const;
  /// Unwrapped counter of the last frame; valid once a frame was seen.
  [[nodiscard]] bool has_frame() const { return have_last_; }
  [[nodiscard]] std::uint64_t last_counter() const { return last_; }

 private:
  packet_decoder packets_;
  stream_stats stats_;
  frame scratch_;
  bool have_last_ = false;
  std::uint64_t last_ = 0;
  std::uint32_t last_wire_ = 0;  // the device's counter, which after a reset differs from last_
};

}  // namespace knotstream::packets
