#pragma once
/// \file
/// TRC (Motion Analysis / OpenSim marker text format) reader and writer over text buffers.
/// Pure: no file I/O, no logging, no throwing on bad data.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::formats {

/// What a TRC header declares, for `knotstream info` and tests.
struct trc_info {
  std::string path_file_type;          ///< line 1 after "PathFileType", e.g. "4\t(X/Y/Z)\t..."
  double data_rate_hz = 0;             ///< DataRate
  double camera_rate_hz = 0;           ///< CameraRate (0 when absent)
  std::size_t declared_frames = 0;     ///< NumFrames
  std::size_t declared_markers = 0;    ///< NumMarkers
  std::string units;                   ///< Units, as stated
  std::size_t data_rows = 0;           ///< data rows actually present
};

/// A decoded TRC file.
struct trc_file {
  trajectory points;
  trc_info info;
};

/// Parse TRC text. Columns are tab-separated (runs of spaces are accepted when a line has no
/// tab); an empty, "NaN" or unparsable cell makes that sample invalid. The frame count is the
/// number of data rows (a different NumFrames is a warning); first_frame is the first row's
/// Frame#. Units "mm", "cm", "m" are converted to millimetres; others are kept with a warning.
/// Errors carry the byte offset of the offending line. Thread-safe.
result<trc_file> read_trc(std::string_view text);

/// Serialise as TRC (PathFileType 4, tab-separated, Units mm, shortest round-trip decimal
/// values, empty cells for invalid samples). Reading the result gives back identical values and
/// validity. Errors: an inconsistent trajectory, a label holding a tab or newline, and model
/// outputs (a channel whose kind is not marker): TRC states one length unit for every column.
result<std::string> write_trc(const trajectory& t);

}  // namespace knotstream::formats
