#pragma once
/// \file
/// Reading a knotstream recording file (docs/protocol.md §7) for the tools: one pass that
/// decodes every frame and accounts for every record, for `info`, `decode` and `compress`.

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "knotstream/client/recorder_stop.hpp"
#include "knotstream/codec/descriptor.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::tools {

/// One session of a recording file. A file spans several when the daemon was restarted under its
/// recorder: each session but the last then ends without END (its daemon died), and each numbers
/// its frames on its own (a replay from 0 each time).
struct recording_session {
  protocol::descriptor descriptor;  ///< its first DESCRIPTOR
  std::size_t epochs = 0;           ///< its DESCRIPTORs
  std::uint64_t records = 0;        ///< its session records
  std::optional<std::uint64_t> first_seq, last_seq;
  std::uint64_t frames_end = 0;        ///< frame_end of its last KNOTS (device frame number)
  std::uint64_t frames_not_final = 0;  ///< decoded past its last final frame (no END): not decoded
  std::optional<protocol::end> end;
  /// Its frames that were final, from its first DESCRIPTOR's first frame, with the trial's
  /// channel kinds and units, parameters and analog data (session::trial_records).
  knotstream::trajectory trajectory;
  /// Frames the KNOTS records declare final (the rows of `trajectory`).
  [[nodiscard]] std::uint64_t frames_complete() const {
    return frames_end - std::min(frames_end, descriptor.first_frame);
  }
};

/// Everything one reading of a recording file found. A file cut short or corrupt is described,
/// not refused: the records before the damage are accounted for and decoded.
struct recording_scan {
  std::uint64_t file_size = 0;
  std::uint64_t complete_size = 0;     ///< offset after the last complete record
  std::uint64_t discarded_bytes = 0;   ///< after the last complete record (cut short, or corrupt)
  std::optional<error> corruption;     ///< a bad header, CRC or record stopped the reading
  std::optional<error> codec_error;    ///< the first payload or state the codec refused

  std::uint64_t records = 0;
  std::map<protocol::record_type, std::uint64_t> records_by_type;  ///< in type order
  std::map<protocol::record_type, std::uint64_t> bytes_by_type;    ///< framing included
  std::uint16_t version = 0;                                       ///< file format version
  std::vector<protocol::descriptor> descriptors;                    ///< one per epoch, in order
  std::vector<protocol::gap> gaps;
  std::vector<protocol::drop> drops;
  std::vector<protocol::skip> skips;
  std::vector<protocol::device_event> device_events;
  std::vector<protocol::index_entry> sync_points;  ///< every SYNC, with its file offset
  std::optional<protocol::time_sync> first_time, last_time;
  std::optional<protocol::end> end;
  std::optional<std::uint64_t> first_seq, last_seq;
  bool has_index = false;  ///< an INDEX closes the file
  std::optional<client::recorder_stop> stopped;  ///< the file ends with the recorder's stop

  std::uint64_t knots = 0;          ///< knots in the decoded KNOTS payloads (all channels)
  std::uint64_t knot_payload_bytes = 0;
  std::uint64_t undecoded_batches = 0;  ///< KNOTS the decoder had no state for (after a SKIP)
  std::uint64_t frames_end = 0;     ///< frame_end of the last KNOTS (device frame number)
  std::uint64_t analog_values = 0;  ///< analog numbers the ANALOG records carry

  /// Every session in the file, in order (none without a DESCRIPTOR).
  std::vector<recording_session> sessions;
};

/// How session `i` of `scan` ended, for a human: "END (source ended)", "cut: the daemon's session
/// ended without END" (another session follows it), the recorder's stop, or the file's cut.
std::string how_it_ended(const recording_scan& scan, std::size_t i);
/// A session id as 32 hex digits.
std::string session_text(const protocol::session_id& id);
/// "session 1 (id ..., 1548 frames, cut: ...)" for each session, joined by "; ".
std::string describe_sessions(const recording_scan& scan);

/// Read and decode a recording file. Throws command_error only when the file cannot be opened or
/// read; damage is reported in the result.
recording_scan scan_recording(const std::filesystem::path& path);

/// True when the file starts with a valid recording file header (magic "KNSTREC\0", CRC).
bool looks_like_recording(const std::filesystem::path& path);

/// Names for a human of the enums a recording carries ("source ended"); never null.
const char* to_text(protocol::end_reason r) noexcept;
const char* to_text(protocol::drop_reason r) noexcept;
const char* to_text(protocol::skip_reason r) noexcept;
const char* to_text(protocol::device_event_kind k) noexcept;
const char* to_text(codec::spline_kind k) noexcept;

/// A decoded session of a recording and what reading it found.
struct decoded_recording {
  knotstream::trajectory trajectory;
  std::size_t session = 1;             ///< which session of the file (from 1)
  std::size_t sessions = 1;            ///< sessions in the file
  std::string ended;                   ///< how_it_ended
  std::uint64_t frames_not_final = 0;  ///< its frames no END made final: not decoded
  std::uint64_t records = 0;
  std::uint64_t discarded_bytes = 0;  ///< a cut-short tail
  std::uint64_t skipped_records = 0;  ///< SKIPs in the file
  std::uint64_t dropped_frames = 0;   ///< DROPs in the file
  double error_bound_mm = 0;          ///< the bound the DESCRIPTOR states
  /// Each channel's kind, unit and bound (session::channel_bounds of its first DESCRIPTOR).
  std::vector<protocol::channel_info> channels;
  std::map<protocol::record_type, std::uint64_t> bytes_by_type;  ///< the file's, framing included
};

/// Decode every session of a recording, one entry each (the counts of SKIPs and DROPs are the
/// file's; of records, the file's, or the session's own records when it holds several). Throws command_error on an unreadable file, and with exit_code::damaged_input on a
/// corrupt one (a file merely cut short is decoded up to its last final frame).
std::vector<decoded_recording> read_recording_sessions(const std::filesystem::path& path);

/// Decode a recording of one session, as read_recording_sessions. A file that spans several is
/// refused (exit_code::usage), naming them: its sessions are not one trajectory.
decoded_recording read_recording_as_trajectory(const std::filesystem::path& path);

}  // namespace knotstream::tools
