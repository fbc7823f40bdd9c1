#pragma once
/// \file
/// trajectory: a recording of marker positions, the type every reader produces and every
/// writer, the codec and the replay source consume.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "knotstream/core/frame.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream {

/// Frames × markers × xyz in millimetres, with a validity flag per sample.
///
/// Layout is frame-major: sample (f, m) is at index f * marker_count() + m. An invalid sample
/// (occluded marker, NaN in the file, ...) has valid == 0 and its position is unspecified (readers
/// store NaN). Plain value type; not synchronised.
struct trajectory {
  double rate_hz = 0;                   ///< frame rate; may be non-integer (65.036 Hz exists)
  std::int64_t first_frame = 1;         ///< frame number of frame index 0, as the file states it
  std::vector<std::string> labels;      ///< one label per marker (trimmed)
  std::string original_units = "mm";    ///< units as stored in the source (positions are in mm)
  std::size_t frames = 0;               ///< number of frames
  std::vector<vec3> positions_mm;       ///< frames * markers positions, frame-major
  std::vector<std::uint8_t> valid;      ///< frames * markers flags: 1 valid, 0 missing
  std::vector<std::string> warnings;    ///< what the reader noticed but could read past

  [[nodiscard]] std::size_t marker_count() const { return labels.size(); }
  [[nodiscard]] std::size_t index(std::size_t frame, std::size_t marker) const {
    return frame * labels.size() + marker;
  }
  [[nodiscard]] const vec3& at(std::size_t frame, std::size_t marker) const {
    return positions_mm[index(frame, marker)];
  }
  [[nodiscard]] bool is_valid(std::size_t frame, std::size_t marker) const {
    return valid[index(frame, marker)] != 0;
  }
  /// Resize to frames × markers (labels must already be set); every sample becomes invalid.
  void resize(std::size_t frame_count);
  /// Number of valid samples of one marker.
  [[nodiscard]] std::size_t valid_count(std::size_t marker) const;
  /// Row `index` as a frame: positions and status (invalid samples occluded). Counter and
  /// times are left 0 for the caller (a replay source, an encoder tool) to set.
  [[nodiscard]] frame frame_at(std::size_t index) const;
  /// Duration in seconds (frames / rate), 0 when the rate is unknown.
  [[nodiscard]] double duration_s() const { return rate_hz > 0 ? double(frames) / rate_hz : 0.0; }
};

}  // namespace knotstream
