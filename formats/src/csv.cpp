#include "knotstream/formats/csv.hpp"

#include "units.hpp"

namespace knotstream::formats {
namespace {

// RFC 4180: quote a field holding a comma, a quote or a line break; double inner quotes.
void append_field(std::string& out, const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) {
    out += s;
    return;
  }
  out += '"';
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

}  // namespace

std::string write_csv(const trajectory& t) {
  const std::size_t markers = t.marker_count();
  std::string out;
  out.reserve(32 + markers * 24 + t.frames * (16 + markers * 36));
  out += "frame,time_s";
  for (const auto& label : t.labels) {
    for (const char* axis : {"_x", "_y", "_z"}) {
      out += ',';
      append_field(out, label + axis);
    }
  }
  out += '\n';
  const bool consistent = t.positions_mm.size() == t.frames * markers && t.valid.size() == t.frames * markers;
  for (std::size_t f = 0; consistent && f < t.frames; ++f) {
    out += std::to_string(t.first_frame + std::int64_t(f));
    out += ',';
    if (t.rate_hz > 0) detail::append_number(out, double(f) / t.rate_hz);
    for (std::size_t m = 0; m < markers; ++m) {
      const std::size_t i = f * markers + m;
      const vec3 p = t.positions_mm[i];
      if (t.valid[i] != 0 && p.finite()) {
        out += ',';
        detail::append_number(out, p.x);
        out += ',';
        detail::append_number(out, p.y);
        out += ',';
        detail::append_number(out, p.z);
      } else {
        out += ",,,";
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace knotstream::formats
