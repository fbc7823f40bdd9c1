#pragma once
/// \file
/// compression_ratio: the one definition of how much smaller knotstream makes a session
/// (docs/protocol.md §9.9), used by every tool, the daemon's STATS, metrics and log, and the docs.
///
/// The base is the session as raw float32 xyz: its frame span (the frames from the DESCRIPTOR's
/// first_frame to the newest KNOTS frame_end: every frame the session has made final, missing
/// and dropped ones included, one row each of what `knotstream decode` writes) times its channel
/// count (the DESCRIPTOR's labels) times 12 bytes. The ratio is that base over the bytes stored
/// (a file's size: header, records and framing) or sent (wire bytes); the payload ratio, shown
/// beside it and always labelled "payload", is the base over the KNOTS payload bytes alone (what
/// the codec made). For a trajectory compressed whole, the span is its rows and the channels its
/// markers. Pure, thread-safe, never throws except std::bad_alloc (describe()).

#include <cstdint>
#include <string>

namespace knotstream::session {

/// Bytes of one raw sample: x, y and z as float32.
inline constexpr std::uint64_t k_raw_sample_bytes = 12;

/// A session's sizes and its two ratios. Plain value type.
struct compression_ratio {
  std::uint64_t raw_bytes = 0;      ///< frames × channels × 12
  std::uint64_t bytes = 0;          ///< stored (file size) or sent (wire bytes)
  std::uint64_t payload_bytes = 0;  ///< KNOTS payloads only

  /// raw_bytes / bytes: the headline ratio (0 while nothing is stored).
  [[nodiscard]] double stored() const noexcept { return over(bytes); }
  /// raw_bytes / payload_bytes: the payload ratio (0 while there is no payload).
  [[nodiscard]] double payload() const noexcept { return over(payload_bytes); }
  /// raw_bytes / n, 0 when n is 0: the one division every ratio above is.
  [[nodiscard]] double over(std::uint64_t n) const noexcept {
    return n == 0 ? 0.0 : static_cast<double>(raw_bytes) / static_cast<double>(n);
  }
};

/// The raw float32 xyz bytes of `frames` frames of `channels` channels.
[[nodiscard]] constexpr std::uint64_t raw_xyz_bytes(std::uint64_t frames, std::uint64_t channels) noexcept {
  return frames * channels * k_raw_sample_bytes;
}

/// The ratios of a session of `frames` × `channels` stored or sent in `bytes`, of which
/// `payload_bytes` are KNOTS payloads.
[[nodiscard]] constexpr compression_ratio measure_ratio(std::uint64_t frames, std::uint64_t channels,
                                                        std::uint64_t bytes, std::uint64_t payload_bytes) noexcept {
  return {raw_xyz_bytes(frames, channels), bytes, payload_bytes};
}

/// How every tool prints the pair: "52.1x (payload 61.3x)"; one decimal; "-" for a ratio whose
/// denominator is 0.
[[nodiscard]] std::string describe(const compression_ratio& r);

}  // namespace knotstream::session
