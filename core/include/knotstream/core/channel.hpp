#pragma once
/// \file
/// What a channel of a trajectory measures: a marker's position, or a model output that a capture
/// system stores as a "point" (Vicon's joint angles, forces, moments, powers, scalars). Each kind
/// has its own unit and its own error bound: a joint angle is bounded in degrees, never in mm.

#include <cstdint>
#include <optional>
#include <string_view>

namespace knotstream {

/// Serialised (DESCRIPTOR channel table, docs/protocol.md): values are never renumbered.
enum class channel_kind : std::uint8_t {
  marker = 1,  ///< a marker's position (mm)
  angle = 2,   ///< a joint or segment angle (POINT:ANGLES; deg)
  force = 3,   ///< a joint force (POINT:FORCES; N, N/kg)
  moment = 4,  ///< a joint moment (POINT:MOMENTS; Nmm, Nmm/kg)
  power = 5,   ///< a joint power (POINT:POWERS; W, W/kg)
  scalar = 6,  ///< any other computed value (POINT:SCALARS, ...)
};

/// Every kind, in value order (for help texts, config keys and tests).
inline constexpr channel_kind k_channel_kinds[] = {channel_kind::marker, channel_kind::angle,
                                                   channel_kind::force,  channel_kind::moment,
                                                   channel_kind::power,  channel_kind::scalar};

/// "marker", "angle", "force", "moment", "power", "scalar"; "unknown" for other values (a newer
/// writer's kind: kept and shown, never refused).
[[nodiscard]] std::string_view to_string(channel_kind k) noexcept;
/// The kind named by to_string, or nullopt.
[[nodiscard]] std::optional<channel_kind> parse_channel_kind(std::string_view name) noexcept;
/// True for the kinds that are not marker positions (model outputs).
[[nodiscard]] constexpr bool is_model_output(channel_kind k) noexcept { return k != channel_kind::marker; }

}  // namespace knotstream
