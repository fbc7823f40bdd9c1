#pragma once
/// \file
/// knot_decoder: pure reconstruction of a knotstream codec stream (descriptor, batches, sync
/// points). Reconstructs any frame of any channel and evaluates the continuous curve at any time.
/// It also decodes the offline file formats (spline kinds natural_cubic_offline and
/// natural_cubic_sync): the same calls, with payloads that each carry whole channels.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "knotstream/codec/descriptor.hpp"
#include "knotstream/codec/hermite.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// One run of valid samples of a channel: knots[0].frame .. knots.back().frame, all valid.
struct decoded_run {
  std::vector<hermite_knot> knots;  ///< at least one; a run is closed when `closed`
  bool closed = false;              ///< the encoder signalled the run's end (a gap follows)
  /// Natural spline kinds: second derivative at each knot, mm/frame² (the curve is the natural
  /// cubic spline through the knots' positions; their tangents are its slopes, informative).
  /// Empty for the Hermite stream, whose curve is hermite_eval between knots.
  std::vector<vec3> moments_mm_per_frame2;
};

/// The curve of run `r` at frame time t, r.knots.front().frame <= t <= r.knots.back().frame: the
/// decoder's own evaluation (Hermite or natural by the run), as sample() and evaluate() use it.
vec3 evaluate_run(const decoded_run& r, double t);

/// The decoder. Not thread-safe; never throws except std::bad_alloc. Malformed input gives an
/// error and leaves the decoder in an unspecified (but memory-safe) state: apply a sync point.
class knot_decoder {
 public:
  /// Build from serialised descriptor bytes.
  static result<knot_decoder> create(std::span<const std::uint8_t> descriptor_bytes);
  /// Build from a descriptor.
  static result<knot_decoder> create(const codec_descriptor& descriptor);

  knot_decoder(knot_decoder&&) noexcept;
  knot_decoder& operator=(knot_decoder&&) noexcept;
  knot_decoder(const knot_decoder&);
  ~knot_decoder();

  [[nodiscard]] const codec_descriptor& descriptor() const;

  /// Start (or restart) from a sync point: drops nothing already decoded, replaces channel state.
  /// Offline kinds have no sync points: an error.
  result<void> apply_sync(std::span<const std::uint8_t> sync_bytes);
  /// Decode the next batch, in stream order. Returns the number of knots it carried. Offline
  /// kinds: the next payload (channels in order); frames are decoded once the last one is in.
  result<std::uint32_t> decode_batch(std::span<const std::uint8_t> payload);

  /// The reconstructed sample of `channel` at integer frame index, or nullopt when the encoder saw
  /// no valid sample there (or it is not decoded yet).
  [[nodiscard]] std::optional<vec3> sample(std::size_t channel, std::int64_t frame) const;
  /// The curve at any frame time (fractional: resampling to another rate), nullopt outside runs.
  [[nodiscard]] std::optional<vec3> evaluate(std::size_t channel, double frame_time) const;
  /// Frame index up to which batches have been decoded (last_frame of the last batch), -1 before.
  [[nodiscard]] std::int64_t decoded_through() const;
  /// Last frame of `channel` whose reconstruction is final (its last knot), or -1.
  [[nodiscard]] std::int64_t covered_through(std::size_t channel) const;
  /// The runs of a channel decoded so far, oldest first.
  [[nodiscard]] std::span<const decoded_run> runs(std::size_t channel) const;
  /// Forget what frames before `frame` need: runs that ended before it, and the knots of a longer
  /// run before the segment holding `frame` (bounded memory for a live client; sample() and
  /// evaluate() at `frame` and later are unchanged).
  void discard_before(std::int64_t frame);

 private:
  struct impl;
  explicit knot_decoder(std::unique_ptr<impl> p);
  std::unique_ptr<impl> impl_;
};

}  // namespace knotstream::codec
