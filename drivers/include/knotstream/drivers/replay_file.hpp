#pragma once
/// \file
/// The files a replay_source plays, recognised by their content: C3D and TRC (through
/// knotstream::formats) and knotstream recordings (.ksr, docs/protocol.md §7), decoded to the
/// frames a subscriber would reconstruct (session::sample_decoder).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>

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

/// What a replay kept of a knotstream recording that was cut short (docs/protocol.md §7,
/// "Truncation"): a file that ends inside a record (its writer crashed, the disk filled up) or
/// after a complete record but without the session's END (its recorder was stopped, or the
/// daemon's spool of a daemon that died). Every complete record before the cut is replayed; the
/// frames kept are those whose reconstruction was final before the cut, so they equal, bit for
/// bit, the same frames of the whole file.
struct recording_cut {
  std::uint64_t at_byte = 0;          ///< file offset after the last complete record: the cut
  std::uint64_t discarded_bytes = 0;  ///< bytes after it (an incomplete record); 0: no END
  std::uint64_t frames = 0;           ///< frames recovered (rows of the trajectory)
  /// "cut short at byte N: the last D bytes are an incomplete record ...; F frames recovered".
  [[nodiscard]] std::string describe() const;
};

/// Decode a knotstream recording held in memory into a trajectory: labels and rate from its
/// first DESCRIPTOR, row 0 at the DESCRIPTOR's first_frame, one row per session frame up to the
/// last frame decoded. Samples the session did not carry (occluded markers, GAPs, frames a DROP
/// reports lost) stay invalid.
///
/// A file cut short (a record cut in the middle, or no END after the last session record) is
/// never taken silently: with `cut` given, the trajectory holds the frames recovered from the
/// complete records before the cut and `*cut` says where the cut is and how many frames were
/// kept (nullopt for a whole file); without it, a file cut short is an error saying the same.
/// Errors (message, and the byte offset where known): a bad header or version, a corrupt record
/// (a bad CRC or invalid body, or a record whose length runs past the end of the file although
/// complete records follow it: bad bytes, not a cut), no DESCRIPTOR, a second session (a daemon
/// restarted under its recorder), a new epoch with other labels or rate, a codec payload the
/// decoder rejects, no frame complete before a cut. Pure;
/// never throws except std::bad_alloc.
[[nodiscard]] result<trajectory> decode_knotstream_recording(std::span<const std::uint8_t> file,
                                                             std::optional<recording_cut>* cut = nullptr);

/// Load a file to replay, chosen by its content (sniff_recording), else by its extension
/// (.c3d, .trc, .ksr). A knotstream recording cut short is kept or refused as
/// decode_knotstream_recording says (`cut`: nullopt for every other file and every whole one).
/// Errors name the file and what is wrong; never throws except std::bad_alloc.
[[nodiscard]] result<trajectory> load_replay_recording(const std::filesystem::path& path,
                                                       std::optional<recording_cut>* cut = nullptr);

}  // namespace knotstream::drivers
