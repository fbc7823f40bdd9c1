#pragma once
/// \file
/// compress_to_recording: a whole trajectory through the session pipeline into the bytes of a
/// recording file, with the pipeline's counters. Pure: no file I/O (the caller writes the bytes).
///
/// The one trajectory -> recording loop: `knotstream compress` (stream mode), the .ksr replay
/// tests and the replay benchmark all call it, so what they make is byte for byte what
/// knotstreamd would spool for the same frames.

#include <cstdint>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::session {

/// A whole recording file: its bytes and what the pipeline counted making them.
struct recording_file {
  std::vector<std::uint8_t> bytes;  ///< the file header, then every record of the session
  session_counters counters;        ///< records, knots, syncs, gaps, ... of the session
};

/// The file header, then the records of one session of every row of `t` (frame counters from
/// t.first_frame, device times from the rate), ended as source_ended. What `knotstream compress`
/// writes in stream mode.
[[nodiscard]] result<recording_file> compress_to_recording(const trajectory& t, const pipeline_config& config,
                                                           const source_identity& id);

}  // namespace knotstream::session
