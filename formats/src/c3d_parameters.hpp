#pragma once
// The C3D parameter-section parser, shared by the reader and by the writer (which parses a kept
// section, trajectory::parameters, to write its groups again): one parser.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "knotstream/formats/c3d.hpp"

namespace knotstream::formats::detail {

/// A POINT parameter that lists model outputs by label, the kind of channel it lists, and the
/// POINT parameter that states their unit (with the unit assumed when it is absent).
struct c3d_model_list {
  std::string_view list;
  channel_kind kind;
  std::string_view units_parameter;
  std::string_view default_unit;
};

/// The model-output lists, in the order a label listed twice is resolved (first wins). The
/// writer writes the first list of each kind. REACTIONS (ground reactions a model computed) are
/// forces.
inline constexpr c3d_model_list k_c3d_model_lists[] = {
    {"ANGLES", channel_kind::angle, "ANGLE_UNITS", "deg"},
    {"FORCES", channel_kind::force, "FORCE_UNITS", "N"},
    {"MOMENTS", channel_kind::moment, "MOMENT_UNITS", "Nmm"},
    {"POWERS", channel_kind::power, "POWER_UNITS", "W"},
    {"SCALARS", channel_kind::scalar, "SCALAR_UNITS", ""},
    {"REACTIONS", channel_kind::force, "FORCE_UNITS", "N"},
};

/// The group/parameter chain of `in` from byte `start` up to `limit` (exclusive), numbers
/// decoded for `processor`. A record that does not fit ends the chain with a warning; the
/// records before it are kept. Parameters of an undefined group are dropped with a warning.
std::vector<c3d_group> parse_c3d_parameters(std::span<const std::uint8_t> in,
                                            c3d_processor processor, std::size_t start,
                                            std::size_t limit, std::vector<std::string>& warnings);

}  // namespace knotstream::formats::detail
