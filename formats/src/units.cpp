#include "units.hpp"

#include <array>
#include <charconv>
#include <system_error>

namespace knotstream::formats::detail {

std::string_view trim(std::string_view s) {
  constexpr std::string_view k_space{" \t\r\n\0", 5};
  const auto b = s.find_first_not_of(k_space);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(k_space);
  return s.substr(b, e - b + 1);
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto lower = [](char c) { return (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c; };
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

std::optional<double> mm_per_unit(std::string_view units) {
  const std::string_view u = trim(units);
  for (const char* name : {"mm", "millimeter", "millimeters", "millimetre", "millimetres"}) {
    if (iequals(u, name)) return 1.0;
  }
  for (const char* name : {"cm", "centimeter", "centimeters", "centimetre", "centimetres"}) {
    if (iequals(u, name)) return 10.0;
  }
  // "mete": c3d.org sample15 truncates "meters" to four characters.
  for (const char* name : {"m", "meter", "meters", "metre", "metres", "mete"}) {
    if (iequals(u, name)) return 1000.0;
  }
  return std::nullopt;
}

void append_number(std::string& out, double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

std::optional<double> parse_number(std::string_view s) {
  s = trim(s);
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace knotstream::formats::detail
