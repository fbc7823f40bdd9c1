#pragma once
/// \file
/// CSV export of a trajectory (RFC 4180 quoting), and the reader of that layout. Pure.

#include <string>
#include <string_view>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::formats {

/// One row per frame: `frame,time_s,<label>_x,<label>_y,<label>_z,...` with marker positions in
/// millimetres (shortest round-trip decimals), time_s = frame index / rate_hz (empty when the
/// rate is unknown), and empty cells for an invalid sample. A model output's columns name its
/// kind and unit, `<label>_x (angle deg)`, and hold its values in that unit (`(scalar)` when
/// it has no unit). Labels holding a comma, quote or line break are quoted. Lines end in "\n".
/// Never fails; thread-safe.
std::string write_csv(const trajectory& t);

/// Options of read_csv.
struct csv_read_options {
  /// Frame rate in Hz to use instead of the one the time column gives (0: take the time
  /// column's; a different one is a warning). The only rate of a file with an empty time column
  /// or a single row.
  double rate_hz = 0;
};

/// Parse the layout write_csv writes (RFC 4180: quoted fields, "" inside quotes, CRLF or LF;
/// blank lines are skipped). The header names `frame`, `time_s`, then `<label>_x`, `<label>_y`,
/// `<label>_z` per marker (with ` (<kind> <unit>)` after each for a model output, which sets
/// the trajectory's kinds and units; none: kinds and units stay empty); each row has as many
/// fields; frame numbers increase by 1; time_s is
/// empty in every row or a strictly increasing number in every row, and gives the rate (the one
/// that reproduces every time at the precision it is written with); a marker's three cells are
/// all numbers (valid) or all empty or NaN (invalid). Values are millimetres and are kept
/// exactly as written (the nearest double). Errors name the line (1-based) and carry the byte
/// offset of its record; they never throw. Thread-safe.
result<trajectory> read_csv(std::string_view text, const csv_read_options& options = {});

}  // namespace knotstream::formats
