#include "knotstream/core/units.hpp"

#include <charconv>
#include <cmath>
#include <string>

namespace knotstream {
namespace {

struct number_and_unit {
  double value = 0;
  std::string_view unit;
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

result<number_and_unit> split(std::string_view text, std::string_view what) {
  text = trim(text);
  number_and_unit out;
  const auto* first = text.data();
  const auto* last = text.data() + text.size();
  auto [end, ec] = std::from_chars(first, last, out.value);
  if (ec != std::errc{} || end == first) {
    return make_error("'" + std::string(text) + "' is not a " + std::string(what));
  }
  if (!std::isfinite(out.value)) return make_error("'" + std::string(text) + "' is not finite");
  out.unit = trim(std::string_view(end, static_cast<std::size_t>(last - end)));
  return out;
}

}  // namespace

result<double> parse_length_mm(std::string_view text) {
  auto parsed = split(text, "length (e.g. 0.5cm, 5mm)");
  if (!parsed) return parsed.err();
  const auto [value, unit] = *parsed;
  double scale = 0;
  if (unit == "mm") scale = 1;
  else if (unit == "cm") scale = 10;
  else if (unit == "m") scale = 1000;
  else if (unit == "um") scale = 0.001;
  else if (unit.empty()) {
    return make_error("length '" + std::string(trim(text)) + "' needs a unit: " + std::string(k_length_units) +
                      " (e.g. 5mm or 0.5cm)");
  } else {
    return make_error("unknown length unit '" + std::string(unit) + "' in '" + std::string(trim(text)) +
                      "' (use " + std::string(k_length_units) + ")");
  }
  return value * scale;
}

result<std::chrono::microseconds> parse_duration(std::string_view text) {
  auto parsed = split(text, "duration (e.g. 100ms, 2s)");
  if (!parsed) return parsed.err();
  const auto [value, unit] = *parsed;
  double us_per_unit = 0;
  if (unit == "us") us_per_unit = 1;
  else if (unit == "ms") us_per_unit = 1e3;
  else if (unit == "s") us_per_unit = 1e6;
  else if (unit == "min") us_per_unit = 60e6;
  else if (unit == "h") us_per_unit = 3600e6;
  else if (unit.empty()) return make_error("duration '" + std::string(text) + "' needs a unit: us, ms, s, min or h (e.g. 100ms)");
  else return make_error("unknown duration unit '" + std::string(unit) + "' (use us, ms, s, min, h)");
  if (value < 0) return make_error("duration '" + std::string(text) + "' is negative");
  const double us = value * us_per_unit;
  if (us > 1e15) return make_error("duration '" + std::string(text) + "' is too long");
  return std::chrono::microseconds(static_cast<std::int64_t>(std::llround(us)));
}

}  // namespace knotstream
