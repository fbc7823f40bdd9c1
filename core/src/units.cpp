#include "knotstream/core/units.hpp"

#include <charconv>
#include <cmath>
#include <span>
#include <string>
#include <utility>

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

struct unit_factor {
  std::string_view unit;
  double factor;  // of the family's base unit
};

// The families of the kinds: every unit a bound or a channel may be given in, with its size in
// the family's first unit. (Markers' lengths: parse_length_mm's units.)
constexpr unit_factor k_length[] = {{"mm", 1}, {"cm", 10}, {"m", 1000}, {"um", 0.001}};
constexpr unit_factor k_angle[] = {{"deg", 1}, {"degree", 1}, {"degrees", 1}, {"\xc2\xb0", 1},
                                   {"rad", 57.295779513082320876798154814105}};
constexpr unit_factor k_force[] = {{"N", 1}, {"kN", 1000}};
constexpr unit_factor k_moment[] = {{"Nmm", 1}, {"N.mm", 1}, {"N*mm", 1}, {"Nm", 1000}, {"N.m", 1000}, {"N*m", 1000}};
constexpr unit_factor k_power[] = {{"W", 1}, {"mW", 0.001}, {"kW", 1000}};

std::span<const unit_factor> family_of(channel_kind kind) {
  switch (kind) {
    case channel_kind::marker: return k_length;
    case channel_kind::angle: return k_angle;
    case channel_kind::force: return k_force;
    case channel_kind::moment: return k_moment;
    case channel_kind::power: return k_power;
    case channel_kind::scalar: break;
  }
  return {};
}

std::optional<double> factor_in(std::span<const unit_factor> family, std::string_view unit) {
  for (const auto& u : family) {
    if (u.unit == unit) return u.factor;
  }
  return std::nullopt;
}

// "Nmm/kg" -> ("Nmm", true).
std::pair<std::string_view, bool> per_kilogram(std::string_view unit) {
  constexpr std::string_view suffix = "/kg";
  if (unit.size() > suffix.size() && unit.substr(unit.size() - suffix.size()) == suffix)
    return {trim(unit.substr(0, unit.size() - suffix.size())), true};
  return {unit, false};
}

}  // namespace

std::string_view bound_units(channel_kind kind) noexcept {
  switch (kind) {
    case channel_kind::marker: return k_length_units;
    case channel_kind::angle: return "deg or rad";
    case channel_kind::force: return "N or kN (or per kg: N/kg)";
    case channel_kind::moment: return "Nmm or Nm (or per kg: Nmm/kg)";
    case channel_kind::power: return "W, mW or kW (or per kg: W/kg)";
    case channel_kind::scalar: return "the scalars' own unit (or none)";
  }
  return "";
}

result<quantity> parse_bound(std::string_view text, channel_kind kind) {
  auto parsed = split(text, "bound (e.g. 5mm, 0.1deg, 1Nmm)");
  if (!parsed) return parsed.err();
  const auto [value, unit] = *parsed;
  if (value < 0) return make_error("bound '" + std::string(trim(text)) + "' is negative");
  if (kind == channel_kind::scalar) return quantity{value, std::string(unit)};
  if (kind == channel_kind::marker) {
    auto mm = parse_length_mm(text);
    if (!mm) return mm.err();
    return quantity{*mm, "mm"};
  }
  const std::string kind_name(to_string(kind));
  if (unit.empty()) {
    return make_error(kind_name + " bound '" + std::string(trim(text)) + "' needs a unit: " +
                      std::string(bound_units(kind)));
  }
  if (!factor_in(family_of(kind), per_kilogram(unit).first)) {
    return make_error("unknown " + kind_name + " unit '" + std::string(unit) + "' in '" + std::string(trim(text)) +
                      "' (use " + std::string(bound_units(kind)) + ")");
  }
  return quantity{value, std::string(unit)};
}

std::optional<double> in_unit(const quantity& q, std::string_view unit) {
  const auto [from, from_per_kg] = per_kilogram(q.unit);
  const auto [to, to_per_kg] = per_kilogram(trim(unit));
  if (q.unit.empty()) return q.value;  // a bare number: in the channel's own unit
  if (from_per_kg && !to_per_kg) return std::nullopt;  // a normalised bound on absolute values
  if (from == to) return q.value;
  for (const channel_kind k : k_channel_kinds) {
    const auto family = family_of(k);
    const auto a = factor_in(family, from);
    const auto b = factor_in(family, to);
    if (a && b) return q.value * *a / *b;
  }
  return std::nullopt;
}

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
