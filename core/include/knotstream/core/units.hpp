#pragma once
/// \file
/// Quantities with units as users type them on command lines and in config files.

#include <chrono>
#include <string_view>

#include "knotstream/core/result.hpp"

namespace knotstream {

/// The length units parse_length_mm accepts, for messages and help texts.
inline constexpr std::string_view k_length_units = "um, mm, cm or m";

/// Parse a length into millimetres: "0.5cm", "5mm", "5 mm", "0.005m", "500um". A number without
/// a unit is an error (it used to mean cm in one tool and be refused by another): every option
/// and config key that takes a length parses it here. Errors name the accepted units.
result<double> parse_length_mm(std::string_view text);

/// Parse a duration: "100ms", "2s", "1.5s", "5min", "1h", "250us". Bare numbers are rejected.
result<std::chrono::microseconds> parse_duration(std::string_view text);

}  // namespace knotstream
