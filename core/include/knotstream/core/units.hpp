#pragma once
/// \file
/// Quantities with units as users type them on command lines and in config files.

#include <chrono>
#include <string_view>

#include "knotstream/core/result.hpp"

namespace knotstream {

/// Parse a length into millimetres: "0.5cm", "5mm", "5 mm", "0.005m". A bare number is taken
/// as centimetres only when `bare_unit_mm` is 10 (the paper's ErrLim unit); pass 0 to reject
/// bare numbers. Errors say what was expected.
result<double> parse_length_mm(std::string_view text, double bare_unit_mm = 0);

/// Parse a duration: "100ms", "2s", "1.5s", "5min", "1h", "250us". Bare numbers are rejected.
result<std::chrono::microseconds> parse_duration(std::string_view text);

}  // namespace knotstream
