#pragma once
/// \file
/// compression_ratio: the one definition of how much smaller knotstream makes a session
/// (docs/protocol.md §9.9), used by every tool, the daemon's STATS, metrics and log, and the docs.
///
/// The base is the session as raw float32 xyz: its frame span (the frames from the DESCRIPTOR's
/// first_frame to the newest KNOTS frame_end: every frame the session has made final, missing
/// and dropped ones included, one row each of what `knotstream decode` writes) times its channel
/// count (the DESCRIPTOR's labels) times 12 bytes. The ratio is the whole trial as raw float32
/// (that base, plus 4 bytes for each analog number the session carries: a file of a trial with
/// force plates stores them too) over the bytes stored (a file's size: header, records and
/// framing) or sent (wire bytes); the payload ratio, shown beside it and always labelled
/// "payload", is the xyz base over the KNOTS payload bytes alone (what the codec made). For a
/// trajectory compressed whole, the span is its rows and the channels its markers. Pure,
/// thread-safe, never throws except std::bad_alloc (describe()).

#include <cstdint>
#include <string>

namespace knotstream::session {

/// Bytes of one raw sample: x, y and z as float32.
inline constexpr std::uint64_t k_raw_sample_bytes = 12;
/// Bytes of one raw analog number: a float32.
inline constexpr std::uint64_t k_raw_analog_bytes = 4;

/// A session's sizes and its two ratios. Plain value type.
struct compression_ratio {
  std::uint64_t raw_bytes = 0;      ///< frames × channels × 12
  std::uint64_t bytes = 0;          ///< stored (file size) or sent (wire bytes)
  std::uint64_t payload_bytes = 0;  ///< KNOTS payloads only
  std::uint64_t analog_raw_bytes = 0;  ///< analog numbers × 4 (0: no analog data)

  /// The whole trial as raw float32: xyz and analog.
  [[nodiscard]] std::uint64_t trial_raw_bytes() const noexcept { return raw_bytes + analog_raw_bytes; }
  /// trial_raw_bytes / bytes: the headline ratio (0 while nothing is stored).
  [[nodiscard]] double stored() const noexcept { return divide(trial_raw_bytes(), bytes); }
  /// raw_bytes / payload_bytes: the payload ratio (0 while there is no payload).
  [[nodiscard]] double payload() const noexcept { return over(payload_bytes); }
  /// raw_bytes / n, 0 when n is 0.
  [[nodiscard]] double over(std::uint64_t n) const noexcept { return divide(raw_bytes, n); }
  /// a / n, 0 when n is 0: the one division every ratio above is.
  [[nodiscard]] static double divide(std::uint64_t a, std::uint64_t n) noexcept {
    return n == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(n);
  }
};

/// The raw float32 xyz bytes of `frames` frames of `channels` channels.
[[nodiscard]] constexpr std::uint64_t raw_xyz_bytes(std::uint64_t frames, std::uint64_t channels) noexcept {
  return frames * channels * k_raw_sample_bytes;
}

/// The ratios of a session of `frames` × `channels` (and `analog_values` analog numbers) stored
/// or sent in `bytes`, of which `payload_bytes` are KNOTS payloads.
[[nodiscard]] constexpr compression_ratio measure_ratio(std::uint64_t frames, std::uint64_t channels,
                                                        std::uint64_t bytes, std::uint64_t payload_bytes,
                                                        std::uint64_t analog_values = 0) noexcept {
  return {raw_xyz_bytes(frames, channels), bytes, payload_bytes, analog_values * k_raw_analog_bytes};
}

/// How every tool prints the pair: "52.1x (payload 61.3x)"; one decimal; "-" for a ratio whose
/// denominator is 0.
[[nodiscard]] std::string describe(const compression_ratio& r);

}  // namespace knotstream::session
