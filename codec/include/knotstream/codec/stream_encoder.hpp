#pragma once
/// \file
/// stream_encoder: the live, error-bounded, latency-bounded asynchronous resampler the daemon runs.
///
/// Frames go in one at a time; encoded batches come out (opaque bytes for the wire, plus side
/// information for the daemon). Every valid sample is reconstructed by knot_decoder within the
/// descriptor's error bound (Euclidean, mm): the encoder checks each sample through the decoder's
/// own arithmetic (hermite_eval, quantisation included) before it commits a knot. Every sample is
/// covered by emitted knots at most max_latency_frames frames after it was pushed.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "knotstream/codec/descriptor.hpp"
#include "knotstream/core/frame.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// What the encoder is asked to do. Plain value type.
struct encoder_config {
  double error_bound_mm = 5.0;                     ///< ErrLim in mm (the paper's 0.5 cm)
  double rate_hz = 100.0;                          ///< input frame rate, > 0
  std::uint32_t channel_count = 0;                 ///< markers per frame, 0..k_max_channels (0: frames alone)
  std::chrono::microseconds max_latency{100'000};  ///< bound on sample-to-emitted-knot delay
  std::int64_t first_frame_number = 0;             ///< source frame number of frame index 0 (metadata)
  /// Batch cadence in frames; 0 picks the latency in frames (fewest batches within the bound).
  std::uint32_t batch_frames = 0;
  /// Layout version to write (k_codec_oldest_version .. k_codec_version): an older one for
  /// decoders that predate the current one, at its cost in bytes.
  std::uint8_t codec_version = k_codec_version;
};

/// A marker not seen (or with non-finite / out-of-range coordinates) from `first` to `last`
/// frame index inclusive. Reported once the gap is known to have ended or at finish().
struct gap_event {
  std::uint32_t channel = 0;
  std::int64_t first = 0;
  std::int64_t last = 0;
};

/// One encoded batch: the payload for the wire plus what the daemon may want to know about it.
struct batch {
  std::vector<std::uint8_t> payload;  ///< opaque bytes for knot_decoder::decode_batch
  std::int64_t first_frame = 0;       ///< first frame index this batch completes
  std::int64_t last_frame = 0;        ///< last frame index pushed when it was emitted
  bool resets_models = false;         ///< first batch after a sync point (entropy models reset)
  std::uint32_t knots = 0;            ///< knots carried (all channels)
  std::vector<gap_event> gaps;        ///< gaps that ended within this batch's commits
};

/// Encoder statistics (a pure library returns them rather than logging).
struct encoder_stats {
  std::uint64_t frames = 0;             ///< frames pushed (including skipped frame indices)
  std::uint64_t valid_samples = 0;      ///< samples that entered a run
  std::uint64_t out_of_range = 0;       ///< finite samples treated as missing: beyond the grid range
  std::uint64_t knots = 0;              ///< knots emitted
  std::uint64_t runs = 0;               ///< runs of valid samples started
  std::uint64_t payload_bytes = 0;      ///< sum of batch payload sizes
  std::uint64_t batches = 0;
  std::uint32_t max_latency_frames = 0; ///< worst observed sample-to-emission delay, frames
  /// Largest Euclidean error (mm) of any committed valid sample, as the decoder will reconstruct it
  /// (computed with the decoder's arithmetic during the encoder's proof; always <= the bound).
  double max_error_mm = 0;
};

/// The streaming encoder. Not thread-safe (one owner); memory per channel is bounded by the
/// latency window. Never throws except std::bad_alloc.
class stream_encoder {
 public:
  /// Validate the configuration and build an encoder.
  static result<stream_encoder> create(const encoder_config& config);

  stream_encoder(stream_encoder&&) noexcept;
  stream_encoder& operator=(stream_encoder&&) noexcept;
  ~stream_encoder();

  /// The stream's descriptor (send serialize(descriptor()) before any batch).
  [[nodiscard]] const codec_descriptor& descriptor() const;

  /// Feed frame `frame_index` (0-based, strictly increasing; skipped indices count as frames where
  /// every marker was missing). positions_mm and valid hold channel_count entries; a sample is
  /// used when valid != 0 and its coordinates are finite. Appends 0 or 1 batch to `out`.
  result<void> push(std::int64_t frame_index, std::span<const vec3> positions_mm,
                    std::span<const std::uint8_t> valid, std::vector<batch>& out);
  /// Same, from a core frame: the frame index is f.counter; valid() decides each sample.
  result<void> push(const frame& f, std::vector<batch>& out);

  /// Flush: commit every pending sample and append the last batch (if any frame is pending).
  void finish(std::vector<batch>& out);

  /// A sync point: bytes from which a fresh decoder decodes every later batch with no earlier
  /// data. The next batch resets the entropy models. Call between pushes, at any time.
  std::vector<std::uint8_t> sync_state();

  [[nodiscard]] const encoder_stats& stats() const;

 private:
  struct impl;
  explicit stream_encoder(std::unique_ptr<impl> p);
  std::unique_ptr<impl> impl_;
};

}  // namespace knotstream::codec
