#pragma once
// Private helpers shared by the readers and writers: unit names, trimming, number text.

#include <optional>
#include <string>
#include <string_view>

namespace knotstream::formats::detail {

/// Millimetres per unit for a length-unit name ("mm", "cm", "m", "metres", ...), trimmed and
/// case-insensitive; nullopt when the name is not a known length unit.
std::optional<double> mm_per_unit(std::string_view units);

/// Without leading and trailing spaces, tabs, CR, LF and NULs.
std::string_view trim(std::string_view s);

/// ASCII case-insensitive equality.
bool iequals(std::string_view a, std::string_view b);

/// Append the shortest decimal text that reads back as exactly `v` (std::to_chars).
void append_number(std::string& out, double v);

/// Parse a whole (trimmed) cell as a double; nullopt on empty or malformed text.
std::optional<double> parse_number(std::string_view s);

}  // namespace knotstream::formats::detail
