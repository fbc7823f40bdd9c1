#pragma once
/// \file
/// C3D (c3d.org) reader and writer over byte buffers. Pure: no file I/O, no logging, no throwing
/// on bad data. See docs/formats.md for what the reader accepts and how it resolves files whose
/// header and parameters disagree.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::formats {

/// The processor type byte of the parameter section: how numbers are encoded.
/// Serialised (it is the C3D byte): values never renumbered.
enum class c3d_processor : std::uint8_t {
  intel = 84,  ///< little-endian integers, IEEE floats
  dec = 85,    ///< little-endian integers, VAX F_floating floats
  mips = 86,   ///< big-endian integers and IEEE floats (SGI/MIPS)
};

/// How 3D point (and analog) samples are stored: chosen by the sign of POINT:SCALE.
enum class c3d_storage : std::uint8_t {
  int16 = 0,    ///< 16-bit integers times |POINT:SCALE|
  float32 = 1,  ///< 32-bit floats in the file's units
};

/// Name of a processor type ("Intel", "DEC", "MIPS").
std::string_view to_string(c3d_processor p);
/// Name of a storage type ("int16", "float").
std::string_view to_string(c3d_storage s);

/// Element type code of a C3D parameter (the C3D byte). Serialised: never renumbered.
enum class c3d_parameter_type : std::int8_t {
  character = -1,
  byte = 1,
  int16 = 2,
  float32 = 4,
};

/// One parameter as stored, decoded into host values.
struct c3d_parameter {
  std::string name;                   ///< as stored (C3D compares names case-insensitively)
  std::string description;            ///< as stored
  c3d_parameter_type type = c3d_parameter_type::byte;
  std::vector<std::uint8_t> dims;     ///< dimensions, first varies fastest; empty: a scalar
  std::vector<double> numbers;        ///< numeric elements (int16 read as signed, byte unsigned)
  std::vector<std::string> strings;   ///< character data split along the first dimension, trimmed
  std::string characters;             ///< character data as stored (untrimmed, every element)
  std::uint64_t offset = 0;           ///< byte offset of the record in the input
};

/// One parameter group with its parameters, in file order.
struct c3d_group {
  std::string name;         ///< as stored
  std::string description;  ///< as stored
  std::int8_t id = 0;       ///< group id (positive)
  std::vector<c3d_parameter> parameters;

  /// The parameter named `name` (case-insensitive), or nullptr.
  [[nodiscard]] const c3d_parameter* find(std::string_view name) const;
};

/// How many samples were missing under each of the three conventions seen in real files.
/// Each missing sample counts once, under the first rule that applies, in this order.
struct c3d_missing_counts {
  std::size_t residual_negative = 0;  ///< residual word < 0
  std::size_t nan_coordinate = 0;     ///< any coordinate NaN (or infinite)
  std::size_t all_zero = 0;           ///< x = y = z = 0 exactly (residual >= 0, finite)
};

/// What a C3D file says about itself beyond the trajectory: for `knotstream info` and for tests.
struct c3d_info {
  c3d_processor processor = c3d_processor::intel;
  c3d_storage storage = c3d_storage::float32;
  double point_scale = -1;            ///< POINT:SCALE (header scale when absent), as stored
  std::size_t point_count = 0;        ///< POINT:USED (header word 2 when absent)
  std::size_t analog_channels = 0;    ///< ANALOG:USED (0 when absent)
  double analog_rate_hz = 0;          ///< ANALOG:RATE (0 when absent)
  std::size_t analog_words_per_frame = 0;  ///< header word 3: analog values per 3D frame
  std::uint16_t header_first_frame = 0;    ///< header word 4 as stored
  std::uint16_t header_last_frame = 0;     ///< header word 5 as stored
  std::optional<std::uint64_t> parameter_frames;  ///< POINT:FRAMES, when present
  std::optional<std::uint64_t> trial_start_field; ///< TRIAL:ACTUAL_START_FIELD, when present
  std::optional<std::uint64_t> trial_end_field;   ///< TRIAL:ACTUAL_END_FIELD, when present
  std::uint64_t declared_frames = 0;  ///< frame count the file declares (after resolution)
  std::uint64_t frames_in_file = 0;   ///< complete frames the data section holds
  std::uint32_t parameter_block = 0;  ///< header byte 0: first block of the parameter section
  std::uint32_t parameter_blocks = 0; ///< parameter-section byte 2: its declared length in blocks
  std::uint32_t data_start_block = 0; ///< the 1-based block where 3D data starts (as used)
  std::uint32_t header_data_start = 0;            ///< header word 9
  std::optional<std::uint32_t> parameter_data_start; ///< POINT:DATA_START, when present
  std::size_t frame_bytes = 0;        ///< bytes per frame (points + analog)
  std::size_t file_bytes = 0;         ///< size of the input
  std::vector<std::uint8_t> model_output;  ///< per point: 1 when listed in POINT:ANGLES/FORCES/
                                           ///< MOMENTS/POWERS/SCALARS (computed, not a marker)
  c3d_missing_counts missing;         ///< why samples were marked invalid
  std::vector<c3d_group> groups;      ///< every parameter group, in file order

  /// The group named `name` (case-insensitive), or nullptr.
  [[nodiscard]] const c3d_group* group(std::string_view name) const;
  /// The parameter group:name (case-insensitive), or nullptr.
  [[nodiscard]] const c3d_parameter* parameter(std::string_view group,
                                               std::string_view name) const;
};

/// A decoded C3D file: the 3D points as a trajectory (in millimetres), and the file's metadata.
struct c3d_file {
  trajectory points;
  c3d_info info;
};

/// Parse a C3D file held in memory. Accepts Intel, DEC and MIPS files, int16 and float storage,
/// and the inconsistent files described in docs/formats.md (warnings land in
/// points.warnings). Marker positions are converted to millimetres from POINT:UNITS ("mm",
/// "cm", "m"); unknown units keep their values and add a warning. Model outputs (the points
/// POINT:ANGLES/FORCES/MOMENTS/POWERS/SCALARS/REACTIONS list) get their kind and their unit
/// (POINT:ANGLE_UNITS, ...; "deg", "N", "Nmm", "W" when absent) in points.kinds/units and keep
/// their values as stored; a file without model outputs leaves kinds and units empty.
/// Missing samples (residual < 0, NaN, x = y = z = 0, model outputs too) are invalid with NaN
/// positions. Every analog channel lands in points.analog as stored (int16 words, unsigned
/// under ANALOG:FORMAT "UNSIGNED", or floats) with its label, description, unit, scale and
/// offset; the parameter section, as stored, in points.parameters (format 1).
/// Errors name the problem and its byte offset. Never throws on bad data; allocates at most a
/// small multiple of bytes.size(). Thread-safe (no shared state).
result<c3d_file> read_c3d(std::span<const std::uint8_t> bytes);

/// Options of write_c3d.
struct c3d_write_options {
  c3d_storage storage = c3d_storage::float32;
  /// For int16 storage: the POINT:SCALE (file units per integer step), > 0. 0 picks the finest
  /// scale that fits the largest coordinate. Ignored for float storage.
  double int16_scale = 0;
};

/// Serialise a trajectory as an Intel C3D file (512-byte blocks: header, parameter section,
/// then point and analog data). Marker values are written in t.original_units when that is
/// "mm", "cm" or "m" (else in mm, units kept as stated), model outputs in their own unit with
/// POINT:ANGLES/FORCES/MOMENTS/POWERS/SCALARS and *_UNITS from t.kinds and t.units; invalid
/// samples as zeros with residual -1. Analog channels (t.analog) follow the points of each frame
/// with their stored numbers unchanged, and the ANALOG group states their labels, descriptions,
/// units, scale, offset, general scale, rate and FORMAT. A kept C3D parameter section
/// (t.parameters, format 1) is written again group by group, parameter by parameter (same type,
/// dimensions and data), but for the parameters that describe the data, which come from the
/// trajectory (docs/formats.md lists them); without one, the file has POINT, ANALOG, TRIAL and
/// MANUFACTURER groups. More than 65535 frames are described by TRIAL:ACTUAL_START_FIELD/
/// END_FIELD. Errors: a label longer than 255 bytes, more than 65535 markers, a negative first
/// frame, a parameter section over 255 blocks, an int16 value out of range, an analog number
/// int16 storage cannot hold, inconsistent analog sizes, model outputs of one kind in two units.
/// Never throws on bad data (std::bad_alloc aside).
result<std::vector<std::uint8_t>> write_c3d(const trajectory& t, const c3d_write_options& options = {});

}  // namespace knotstream::formats
