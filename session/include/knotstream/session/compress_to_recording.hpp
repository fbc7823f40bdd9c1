#pragma once
/// \file
/// compress_to_recording: a whole trajectory through the session pipeline into the bytes of a
/// recording file, with the pipeline's counters. Pure: no file I/O (the caller writes the bytes).
///
/// The one trajectory -> recording loop: `knotstream compress` (stream mode), the .ksr replay
/// tests and the replay benchmark all call it, so what they make holds the records knotstreamd
/// would make for the same frames (in version 1, byte for byte what it spools).

#include <cstdint>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::session {

/// A whole recording file: its bytes and what the pipeline counted making them.
struct recording_file {
  std::vector<std::uint8_t> bytes;  ///< the file header, then every record of the session
  /// Records, knots, syncs, gaps, ... of the session (record_bytes, the version 1 bytes, only in a
  /// version 1 file: a version 2 file's records are framed by its writer).
  session_counters counters;
};

/// The file header, then the records of one session of every row of `t` (frame counters from
/// t.first_frame, device times from the rate), ended as source_ended. What `knotstream compress`
/// writes in stream mode: a version 2 file by default (the records handed to the recording
/// writer); with `file.version` 1, the version 1 record bytes themselves (what knotstreamd spools).
[[nodiscard]] result<recording_file> compress_to_recording(const trajectory& t, const pipeline_config& config,
                                                           const source_identity& id,
                                                           const protocol::recording_options& file = {});

}  // namespace knotstream::session
