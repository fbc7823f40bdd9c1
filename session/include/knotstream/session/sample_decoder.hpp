#pragma once
/// \file
/// sample_decoder: turns the records of a session (from a connection or a recording file) into
/// reconstructed frames, through the codec's stream decoder: the inverse of session_pipeline.
/// Pure (no I/O). Subscribers (`knotstream record`, `tail`), the replay of .ksr files in
/// knotstream::drivers and the benchmarks all decode with it; knotstream::client (the Asio
/// connection) does not depend on it or on the codec.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/vec3.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::session {

/// One reconstructed frame: every channel's position, with validity.
struct decoded_frame {
  std::uint64_t frame = 0;               ///< device frame number
  /// One per channel (unspecified where invalid): a marker's position in mm, a model output in
  /// its own unit (sample_decoder::channels).
  std::vector<vec3> positions_mm;
  std::vector<std::uint8_t> valid;       ///< one per channel: 1 reconstructed, 0 not seen
};

/// Statistics of a sample_decoder.
struct sample_decoder_stats {
  std::uint64_t batches = 0;           ///< KNOTS payloads decoded
  std::uint64_t knots = 0;             ///< knots those payloads carried (all channels)
  std::uint64_t batches_unusable = 0;  ///< KNOTS received while no decoder state was valid
  std::uint64_t frames = 0;            ///< frames emitted
  std::uint64_t syncs_applied = 0;
  /// Frames decoded past the last final frame of a session that stopped without END (at the
  /// next session's DESCRIPTOR, or at finish()): not emitted, as no session made them final.
  std::uint64_t frames_not_final = 0;
};

/// Feed it every record in order; it emits each frame once that frame's reconstruction is
/// final (the codec's latency bound has passed, or the session ended). After a SKIP it waits
/// for the next SYNC. Frames no session made final (a session that stops without END: another
/// session's DESCRIPTOR follows, or the records end) are never emitted, only counted
/// (sample_decoder_stats::frames_not_final). Not synchronised; never throws except std::bad_alloc.
class sample_decoder {
 public:
  sample_decoder();
  ~sample_decoder();
  sample_decoder(sample_decoder&&) noexcept;
  sample_decoder& operator=(sample_decoder&&) noexcept;

  /// Account for one record; frames that became final are appended to `out`. Errors: a codec
  /// descriptor, sync state or payload the codec rejects (the decoder then waits for a SYNC).
  result<void> on_record(const protocol::record& r, std::vector<decoded_frame>& out);
  /// At the end of a stream or file: emit every decoded frame not yet emitted when the session
  /// ended (END); without END the frames past the last final one are counted, not emitted.
  void finish(std::vector<decoded_frame>& out);

  /// Labels of the current descriptor.
  [[nodiscard]] const std::vector<std::string>& labels() const;
  /// The current descriptor's channel table: each channel's kind, unit and bound (empty: every
  /// channel a marker in mm, within DESCRIPTOR.error_bound_mm).
  [[nodiscard]] const std::vector<protocol::channel_info>& channels() const;
  [[nodiscard]] const sample_decoder_stats& stats() const;

 private:
  struct impl;
  std::unique_ptr<impl> impl_;
};

}  // namespace knotstream::session
