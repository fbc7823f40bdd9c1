#pragma once
/// \file
/// CSV export of a trajectory (RFC 4180 quoting). Pure.

#include <string>

#include "knotstream/core/trajectory.hpp"

namespace knotstream::formats {

/// One row per frame: `frame,time_s,<label>_x,<label>_y,<label>_z,...` with positions in
/// millimetres (shortest round-trip decimals), time_s = frame index / rate_hz (empty when the
/// rate is unknown), and empty cells for an invalid sample. Labels holding a comma, quote or line
/// break are quoted. Lines end in "\n". Never fails; thread-safe.
std::string write_csv(const trajectory& t);

}  // namespace knotstream::formats
