#pragma once
/// \file
/// trajectory: a recording of marker positions, the type every reader produces and every
/// writer, the codec and the replay source consume.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "knotstream/core/channel.hpp"
#include "knotstream/core/frame.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream {

/// Analog channels recorded beside the points (force plates, EMG), kept exactly as the source
/// stored them: the stored numbers (a C3D's int16 or float words) with the scale and offset that
/// turn them into values, so that a file written from them holds the same words.
struct analog_set {
  double rate_hz = 0;                  ///< samples per second of every channel, > 0
  std::uint32_t samples_per_frame = 1; ///< analog samples per point frame (rate_hz / point rate)
  std::vector<std::string> labels;     ///< one per channel (trimmed)
  std::vector<std::string> descriptions;  ///< one per channel (may be empty strings)
  std::vector<std::string> units;      ///< one per channel ("V", "N", "Nmm"; may be empty)
  std::vector<double> scale;           ///< one per channel: value = (stored - offset) * scale * general_scale
  std::vector<double> offset;          ///< one per channel
  double general_scale = 1;
  /// Stored numbers, sample-major: sample s (0 .. frames × samples_per_frame) of channel c at
  /// s * channel_count() + c. Floats hold int16 words exactly.
  std::vector<float> stored;

  [[nodiscard]] std::size_t channel_count() const { return labels.size(); }
  [[nodiscard]] std::size_t sample_count() const {
    return labels.empty() ? 0 : stored.size() / labels.size();
  }
  /// The same channels, described the same, with the same stored numbers bit for bit (NaN
  /// payloads and -0 included): what a lossless round trip gives back.
  [[nodiscard]] bool identical(const analog_set& other) const;
  /// The value of sample s of channel c in units[c].
  [[nodiscard]] double value(std::size_t s, std::size_t c) const {
    return (double(stored[s * labels.size() + c]) - offset[c]) * scale[c] * general_scale;
  }
};

/// The source's own description of a trial that knotstream does not interpret (a C3D parameter
/// section: FORCE_PLATFORM, EVENT, SUBJECTS, ...), kept byte for byte so that a file written
/// from the trial carries it again.
struct source_parameters {
  /// Serialised (PARAMETERS record): 1 = a C3D parameter section (its blocks as stored, from the
  /// section's first byte; `processor` says how to read its numbers). 0: none.
  std::uint8_t format = 0;
  std::uint8_t processor = 0;          ///< C3D processor byte (84 Intel, 85 DEC, 86 MIPS)
  std::vector<std::uint8_t> bytes;
  [[nodiscard]] bool empty() const { return format == 0 || bytes.empty(); }
  friend bool operator==(const source_parameters&, const source_parameters&) = default;
};

/// Frames × channels × xyz, with a validity flag per sample. A channel is a marker (positions in
/// millimetres) or a model output stored as a point (an angle in degrees, a moment in Nmm, ...:
/// kinds[c] and units[c] say which; its values stay in that unit, never converted as lengths).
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
  /// One per channel, or empty: every channel a marker. Model outputs keep their own unit.
  std::vector<channel_kind> kinds;
  /// One per channel ("mm" for markers, "deg", "N", "Nmm/kg", ...), or empty: every channel "mm".
  std::vector<std::string> units;
  analog_set analog;                    ///< analog channels (none: no labels)
  source_parameters parameters;         ///< the source's parameter section, when kept

  /// The kind of channel c (marker when `kinds` is empty).
  [[nodiscard]] channel_kind kind(std::size_t c) const {
    return kinds.empty() ? channel_kind::marker : kinds[c];
  }
  /// The unit of channel c's values ("mm" when `units` is empty).
  [[nodiscard]] const std::string& unit(std::size_t c) const;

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
  /// Number of channels that are model outputs (not markers).
  [[nodiscard]] std::size_t model_output_count() const;
  /// A copy with the marker channels only (model outputs left out; analog data and parameters
  /// kept), for a format or a comparison that holds marker positions alone.
  [[nodiscard]] trajectory markers_only() const;
  /// Duration in seconds (frames / rate), 0 when the rate is unknown.
  [[nodiscard]] double duration_s() const { return rate_hz > 0 ? double(frames) / rate_hz : 0.0; }
};

}  // namespace knotstream
