#pragma once
/// \file
/// Whole-recording helpers over the streaming codec, for tools, tests and benchmarks: encode a
/// trajectory frame by frame, count its bytes, decode it back, and measure errors.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "knotstream/codec/stream_encoder.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::codec {

/// One record of an encoded stream, in stream order.
struct stream_record {
  enum class kind : std::uint8_t { batch = 0, sync = 1 };
  kind type = kind::batch;
  std::vector<std::uint8_t> bytes;  ///< batch payload or sync-point bytes
  std::int64_t last_frame = 0;      ///< batch: frame index at emission; sync: last batch's
  std::uint32_t knots = 0;
};

/// A whole encoded recording.
struct encoded_stream {
  std::vector<std::uint8_t> descriptor;  ///< serialize(codec_descriptor)
  std::vector<stream_record> records;
  encoder_stats stats;
};

/// Which encoder compress_trajectory runs. Serialised nowhere (the descriptor's spline kind says it).
enum class compress_mode : std::uint8_t {
  stream = 0,   ///< the live codec (stream_encoder), spline kind hermite_stream
  offline = 1,  ///< the paper's greedy on a grid, spline kind natural_cubic_offline (whole recording)
  sync = 2,     ///< the sync baseline on a grid, spline kind natural_cubic_sync (whole recording)
};

/// Options for compress_trajectory.
struct compress_options {
  encoder_config config;                  ///< channel_count and rate_hz are taken from the trajectory
  std::uint32_t sync_interval_frames = 0; ///< stream mode: a sync point every this many frames (0: none)
  compress_mode mode = compress_mode::stream;  ///< offline and sync use only config.error_bound_mm
};

/// Encode every frame of `t` (frame index = row). Stream mode feeds the frames one at a time; the
/// offline modes see the whole recording and emit one payload per group of channels (usually one),
/// having proved every valid sample within the bound with the decoder's arithmetic.
/// Errors: invalid configuration.
result<encoded_stream> compress_trajectory(const trajectory& t, const compress_options& options);
/// Bytes of the codec's output: descriptor + every batch payload + every sync point.
std::size_t encoded_bytes(const encoded_stream& s);
/// Decode a whole stream (from the descriptor and the first record) into a trajectory with
/// `frames` rows; labels are copied from `labels` (may be empty → "M0", "M1", ...).
result<trajectory> decompress_stream(const encoded_stream& s, std::size_t frames,
                                     const std::vector<std::string>& labels);

/// Error of a reconstruction against the original, over the original's valid samples.
struct error_stats {
  double max_mm = 0;
  double rms_mm = 0;
  std::size_t violations = 0;      ///< valid samples with error > bound (or missing in decode)
  std::size_t validity_mismatches = 0;  ///< samples whose validity differs
  std::size_t samples = 0;         ///< valid samples compared
};
/// Compare `decoded` to `original` sample by sample (Euclidean, mm) against `bound_mm`.
error_stats compare(const trajectory& original, const trajectory& decoded, double bound_mm);

}  // namespace knotstream::codec
