#pragma once
/// \file
/// The files a replay_source plays, recognised by their content: C3D and TRC (through
/// knotstream::formats) and knotstream recordings (.ksr, docs/protocol.md §7), decoded to the
/// frames a subscriber would reconstruct (client::sample_decoder).

#include <cstdint>
#include <filesystem>
#include <span>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::drivers {

/// What a file holds, judged from its first bytes. Serialised in messages only by name.
enum class recording_kind : std::uint8_t {
  unknown = 0,
  c3d = 1,         ///< byte 1 is 0x50 (the C3D key) and byte 0 points at the parameter block
  trc = 2,         ///< text starting with "PathFileType"
  knotstream = 3,  ///< starts with the recording file magic "KNSTREC"
};

/// "C3D", "TRC", "knotstream recording", "unknown".
[[nodiscard]] const char* recording_kind_name(recording_kind k);

/// Recognise a file from its first bytes (16 are enough). Pure.
[[nodiscard]] recording_kind sniff_recording(std::span<const std::uint8_t> head);

/// Decode a knotstream recording held in memory into a trajectory: labels and rate from its
/// first DESCRIPTOR, row 0 at the DESCRIPTOR's first_frame, one row per session frame up to the
/// last frame decoded. Samples the session did not carry (occluded markers, GAPs, frames a DROP
/// reports lost) stay invalid. Errors (message, and the byte offset where known): a bad header or
/// version, a corrupt record, a file cut short in the middle of a record, no DESCRIPTOR, a
/// second session with other labels or rate, a codec payload the decoder rejects. A file that
/// simply ends after a complete record (no END: its recorder was stopped) is accepted. Pure;
/// never throws except std::bad_alloc.
[[nodiscard]] result<trajectory> decode_knotstream_recording(std::span<const std::uint8_t> file);

/// Load a file to replay, chosen by its content (sniff_recording), else by its extension
/// (.c3d, .trc, .ksr). Errors name the file and what is wrong; never throws except
/// std::bad_alloc.
[[nodiscard]] result<trajectory> load_replay_recording(const std::filesystem::path& path);

}  // namespace knotstream::drivers
