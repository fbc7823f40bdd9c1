#pragma once
/// \file
/// recorder_stop: how a recorder that stopped before the session's END closes its file
/// (docs/protocol.md §7, "Stopped by the recorder"). It writes one STATS record of its own,
/// `recorder.stop_reason`, `recorder.stop_frame` and `recorder.last_seq`, after its last session
/// record (and before the INDEX). A reader of any version reads it (STATS is allowed in files,
/// unknown names are ignored); a reader that knows these names tells a file the recorder closed
/// (whole, and it says where and why) from one a crash cut short (no such record at its end).
/// `record --append` continues after it: the next session records follow, and the stop stays in
/// the file as a record of the pause.

#include <cstdint>
#include <optional>
#include <string>

#include "knotstream/protocol/records.hpp"

namespace knotstream::client {

/// Why the recorder stopped. Serialised (as the value of `recorder.stop_reason`); never
/// renumbered. A reader accepts unknown values (a stop all the same, for a reason it cannot name).
enum class stop_reason : std::uint8_t {
  duration = 1,   ///< its time bound (`record --duration`) ran out
  interrupt = 2,  ///< SIGINT (Ctrl-C)
  terminate = 3,  ///< SIGTERM (e.g. systemctl stop)
};

/// A recorder's stop before the session's END. Plain value type.
struct recorder_stop {
  stop_reason reason = stop_reason::duration;
  /// The first frame the file does not hold: the newest KNOTS `frame_end` (before any KNOTS the
  /// DESCRIPTOR's `first_frame`; 0 before any DESCRIPTOR).
  std::uint64_t frame = 0;
  /// The seq of the last session record in the file; absent when it holds none.
  std::optional<std::uint64_t> last_seq;
  friend bool operator==(const recorder_stop&, const recorder_stop&) = default;
};

/// The STATS record that states `s` (the names above; `recorder.last_seq` only when known).
protocol::stats to_stats(const recorder_stop& s);

/// The stop a STATS record states, or nullopt when it is not a recorder's stop (no
/// `recorder.stop_reason`, or values that are not whole numbers in range).
std::optional<recorder_stop> recorder_stop_of(const protocol::stats& s);

/// "its --duration ran out", "SIGINT", "SIGTERM"; "reason N" for an unknown value.
std::string to_text(stop_reason r);

/// "stopped by the recorder at frame N (SIGINT)", for a human.
std::string describe(const recorder_stop& s);

}  // namespace knotstream::client
