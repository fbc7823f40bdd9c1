#pragma once
/// \file
/// Quantities with units as users type them on command lines and in config files.

#include <chrono>
#include <optional>
#include <string>
#include <string_view>

#include "knotstream/core/channel.hpp"
#include "knotstream/core/result.hpp"

namespace knotstream {

/// The length units parse_length_mm accepts, for messages and help texts.
inline constexpr std::string_view k_length_units = "um, mm, cm or m";

/// Parse a length into millimetres: "0.5cm", "5mm", "5 mm", "0.005m", "500um". A number without
/// a unit is an error (it used to mean cm in one tool and be refused by another): every option
/// and config key that takes a length parses it here. Errors name the accepted units.
result<double> parse_length_mm(std::string_view text);

/// A value with the unit it was given in ("0.1deg" -> {0.1, "deg"}).
struct quantity {
  double value = 0;
  std::string unit;
  friend bool operator==(const quantity&, const quantity&) = default;
};

/// The units a bound of `kind` may be given in, for messages and help texts ("deg or rad").
[[nodiscard]] std::string_view bound_units(channel_kind kind) noexcept;

/// Parse the error bound of channels of one kind: a non-negative number and a unit of that kind
/// (angle: deg, rad; force: N, kN; moment: Nmm, Nm; power: W, mW, kW; marker: a length), each
/// optionally per kilogram ("Nmm/kg"). A scalar's unit is whatever its channels use (a bare number
/// bounds scalars without a unit). Errors name the accepted units.
result<quantity> parse_bound(std::string_view text, channel_kind kind);

/// `q` in `unit`, a channel's own unit: converted within the kind's family (0.001Nm in "Nmm" is
/// 1), or equal text. A per-kilogram channel ("Nmm/kg") takes a bound given per kilogram or not
/// ("1Nmm" bounds it to 1 Nmm/kg: normalised values are bounded in their own numbers). nullopt
/// when the units are of different families or unknown.
[[nodiscard]] std::optional<double> in_unit(const quantity& q, std::string_view unit);

/// Parse a duration: "100ms", "2s", "1.5s", "5min", "1h", "250us". Bare numbers are rejected.
result<std::chrono::microseconds> parse_duration(std::string_view text);

}  // namespace knotstream
