#pragma once
/// \file
/// codec_descriptor: everything a decoder needs to turn a stream's batches back into positions,
/// serialised as a fixed 64-byte little-endian record (layout in docs/codec-format.md).

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/core/result.hpp"

namespace knotstream::codec {

/// Version of the descriptor, batch and sync-point layouts, bumped on any incompatible change;
/// encoders write it by default. Decoders read every version from k_codec_oldest_version on.
///  1: the first stream layout.
///  2: a knot's tangent residual is coded with a context per axis from the same knot's position
///     residual on that axis (its sign and size class); otherwise version 1's layout.
///  3: a knot after a one-frame step codes its own step (not its distance from the batch end);
///     the encoder chooses the free tangent of one-frame steps; otherwise version 2's layout.
inline constexpr std::uint8_t k_codec_version = 3;
/// The oldest version decoders still read (and encoders may be asked to write).
inline constexpr std::uint8_t k_codec_oldest_version = 1;
/// True for the versions this build reads and writes.
[[nodiscard]] constexpr bool is_supported_version(std::uint8_t v) {
  return v >= k_codec_oldest_version && v <= k_codec_version;
}
/// Size of a serialised descriptor, bytes.
inline constexpr std::size_t k_descriptor_size = 64;

/// Which curve the knots describe. Serialised: values never renumbered.
enum class spline_kind : std::uint8_t {
  hermite_stream = 1,  ///< piecewise cubic Hermite, knots carry position and tangent (stream mode)
  natural_cubic_offline = 2,  ///< the paper's greedy: natural cubic spline per run, knots per channel
  natural_cubic_sync = 3,     ///< the sync baseline: natural cubic spline per run, shared key frames
};

/// True for the offline file formats (natural cubic spline kinds): whole-recording payloads, no
/// latency bound, no sync points; tangent_divisor, max_latency_frames and batch_frames are 1, 0, 1.
[[nodiscard]] constexpr bool is_natural(spline_kind k) {
  return k == spline_kind::natural_cubic_offline || k == spline_kind::natural_cubic_sync;
}

/// The stream's parameters. Plain value type.
struct codec_descriptor {
  std::uint8_t version = k_codec_version;      ///< layout version (k_codec_oldest_version .. k_codec_version)
  spline_kind kind = spline_kind::hermite_stream;
  double error_bound_mm = 5.0;                 ///< Euclidean bound every valid sample meets, mm
  double position_step_mm = 0.0;               ///< knot position grid step, mm
  std::uint32_t tangent_divisor = 1;           ///< tangent grid step = position_step_mm / divisor, mm/frame
  double rate_hz = 0.0;                        ///< frame rate of the input (0: unknown)
  std::uint32_t channel_count = 0;             ///< markers
  std::uint32_t max_latency_frames = 0;        ///< every sample is covered this many frames after it arrives
  std::uint32_t batch_frames = 1;              ///< a batch is emitted every this many frames
  std::int64_t first_frame_number = 0;         ///< frame number (as the source labels it) of frame index 0

  /// Tangent grid step, mm per frame.
  [[nodiscard]] double tangent_step() const { return position_step_mm / double(tangent_divisor); }
};

/// Largest channel count a descriptor may declare (validated before any allocation).
inline constexpr std::uint32_t k_max_channels = 1u << 16;

/// Check a descriptor's fields are in range (finite positive bound and step, channel count, ...).
result<void> validate(const codec_descriptor& d);
/// Serialise to exactly k_descriptor_size bytes. Never throws except std::bad_alloc.
std::vector<std::uint8_t> serialize(const codec_descriptor& d);
/// Parse and validate k_descriptor_size bytes. Errors carry the offending byte offset.
result<codec_descriptor> parse_descriptor(std::span<const std::uint8_t> bytes);

}  // namespace knotstream::codec
