// TRC reader and writer. The format has no formal specification; this follows the layout
// Motion Analysis and OpenSim write: five header lines, an optional blank line, then one row per
// frame of Frame#, Time and X/Y/Z per marker, tab-separated, empty cells for missing samples.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "knotstream/formats/trc.hpp"
#include "units.hpp"

namespace knotstream::formats {
namespace {

struct line {
  std::string_view text;
  std::size_t offset;
};

// Next line of `text` from `pos` (without the line break; "\r\n" and "\n" both end a line).
bool next_line(std::string_view text, std::size_t& pos, line& out) {
  if (pos >= text.size()) return false;
  const std::size_t end = text.find('\n', pos);
  const std::size_t stop = end == std::string_view::npos ? text.size() : end;
  std::string_view l = text.substr(pos, stop - pos);
  if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  out = {l, pos};
  pos = end == std::string_view::npos ? text.size() : end + 1;
  return true;
}

// Split on tabs; a line without a tab is split on runs of spaces instead.
void split(std::string_view l, std::vector<std::string_view>& fields) {
  fields.clear();
  if (l.find('\t') != std::string_view::npos) {
    std::size_t start = 0;
    while (true) {
      const std::size_t tab = l.find('\t', start);
      fields.push_back(l.substr(start, tab == std::string_view::npos ? l.size() - start : tab - start));
      if (tab == std::string_view::npos) break;
      start = tab + 1;
    }
    return;
  }
  std::size_t i = 0;
  while (i < l.size()) {
    while (i < l.size() && l[i] == ' ') ++i;
    if (i >= l.size()) break;
    const std::size_t j = l.find(' ', i);
    const std::size_t e = j == std::string_view::npos ? l.size() : j;
    fields.push_back(l.substr(i, e - i));
    i = e;
  }
}


}  // namespace

result<trc_file> read_trc(std::string_view text) {
  trc_file file;
  trajectory& t = file.points;
  trc_info& info = file.info;
  std::size_t pos = 0;
  line l{};
  std::vector<std::string_view> f;

  if (text.empty()) return make_error("empty input: not a TRC file", 0);
  if (!next_line(text, pos, l) || detail::trim(l.text).substr(0, 12) != "PathFileType") {
    return make_error("not a TRC file: the first line does not start with PathFileType", 0);
  }
  info.path_file_type = std::string(detail::trim(detail::trim(l.text).substr(12)));

  line keys{}, values{};
  if (!next_line(text, pos, keys) || !next_line(text, pos, values)) {
    return make_error("truncated TRC header: the DataRate/NumFrames lines are missing", pos);
  }
  std::vector<std::string_view> k, v;
  split(keys.text, k);
  split(values.text, v);
  auto header = [&](std::string_view name) -> std::string_view {
    for (std::size_t i = 0; i < k.size() && i < v.size(); ++i) {
      if (detail::iequals(detail::trim(k[i]), name)) return detail::trim(v[i]);
    }
    return {};
  };
  if (auto r = detail::parse_number(header("DataRate")); r && std::isfinite(*r) && *r > 0) {
    info.data_rate_hz = *r;
  }
  if (auto r = detail::parse_number(header("CameraRate")); r && std::isfinite(*r) && *r > 0) {
    info.camera_rate_hz = *r;
  }
  auto count = [&](std::string_view name) -> std::size_t {
    auto r = detail::parse_number(header(name));
    return (r && *r >= 0 && *r < 1e12) ? std::size_t(*r) : 0;
  };
  info.declared_frames = count("NumFrames");
  info.declared_markers = count("NumMarkers");
  info.units = std::string(header("Units"));

  t.rate_hz = info.data_rate_hz > 0 ? info.data_rate_hz : info.camera_rate_hz;
  if (t.rate_hz <= 0) t.warnings.push_back("no usable DataRate or CameraRate; rate unknown");
  double to_mm = 1;
  t.original_units = info.units;
  if (info.units.empty()) {
    t.original_units = "mm";
    t.warnings.push_back("no Units in the TRC header; assuming mm");
  } else if (auto factor = detail::mm_per_unit(info.units)) {
    to_mm = *factor;
  } else {
    t.warnings.push_back("unknown Units '" + info.units + "'; values kept as stored");
  }

  line names{}, axes{};
  if (!next_line(text, pos, names) || !next_line(text, pos, axes)) {
    return make_error("truncated TRC header: the marker-name lines are missing", pos);
  }
  split(names.text, f);
  if (f.empty() || !detail::iequals(detail::trim(f[0]), "Frame#")) {
    return make_error("TRC line 4 must start with Frame#", names.offset);
  }
  // A label heads the first of its three columns; the two after it are empty.
  for (std::size_t i = 2; i < f.size(); ++i) {
    const auto label = detail::trim(f[i]);
    if (!label.empty()) t.labels.emplace_back(label);
  }

  // The data rows decide how many markers there are: a file may name fewer markers than it holds
  // (NumMarkers 66 over 33 names, with coordinates in the unnamed columns). Those are kept, named
  // as unnamed C3D points are (point_<n>), rather than dropped.
  std::size_t rows = 0, widest = 0;  // widest: one past the last non-empty column of any row
  for (std::size_t p = pos; next_line(text, p, l);) {
    const std::size_t last = l.text.find_last_not_of(std::string_view{" \t\r\0", 4});
    if (last == std::string_view::npos) continue;
    ++rows;
    if (l.text.find('\t') != std::string_view::npos) {
      const auto tabs = std::count(l.text.begin(), l.text.begin() + std::ptrdiff_t(last), '\t');
      widest = std::max(widest, std::size_t(tabs) + 1);
    } else {
      split(l.text, f);
      widest = std::max(widest, f.size());
    }
  }
  const std::size_t named = t.labels.size();
  const std::size_t in_data = widest > 2 ? (widest - 2 + 2) / 3 : 0;
  if (in_data > named) {
    for (std::size_t m = named; m < in_data; ++m) t.labels.push_back("point_" + std::to_string(m + 1));
    t.warnings.push_back("NumMarkers is " + std::to_string(info.declared_markers) + " but line 4 names " +
                         std::to_string(named) + " markers; the data rows hold " + std::to_string(in_data) +
                         ": the " + std::to_string(in_data - named) + " unnamed markers are kept as point_" +
                         std::to_string(named + 1) + " to point_" + std::to_string(in_data));
  } else if (info.declared_markers != named) {
    t.warnings.push_back("NumMarkers is " + std::to_string(info.declared_markers) + " but line 4 names " +
                         std::to_string(named) + " markers; using the names");
  }
  const std::size_t markers = t.labels.size();
  // Rows without cells still cost a sample per marker: bound that by the input, as the C3D reader
  // bounds its frames by the data section (a wide line 4 over many bare rows would not fit memory).
  if (markers > 0 && rows > text.size() / markers) {
    return make_error("TRC holds " + std::to_string(rows) + " rows of " + std::to_string(markers) +
                          " markers, more samples than its " + std::to_string(text.size()) +
                          " bytes can describe",
                      names.offset);
  }

  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool first_row = true;
  t.positions_mm.reserve(rows * markers);
  t.valid.reserve(rows * markers);
  while (next_line(text, pos, l)) {
    if (detail::trim(l.text).empty()) continue;
    split(l.text, f);
    const auto frame_no = detail::parse_number(f[0]);
    if (!frame_no || !std::isfinite(*frame_no) || std::abs(*frame_no) > 9.0e15) {
      return make_error("TRC data row does not start with a frame number", l.offset);
    }
    if (first_row) {
      t.first_frame = std::int64_t(*frame_no);
      first_row = false;
    }
    for (std::size_t m = 0; m < markers; ++m) {
      double c[3];
      bool ok = true;
      for (std::size_t a = 0; a < 3; ++a) {
        const std::size_t col = 2 + 3 * m + a;
        const auto r = col < f.size() ? detail::parse_number(f[col]) : std::nullopt;
        ok = ok && r && std::isfinite(*r * to_mm);
        c[a] = ok ? *r : nan;
      }
      if (ok) {
        t.positions_mm.push_back(vec3{c[0] * to_mm, c[1] * to_mm, c[2] * to_mm});
        t.valid.push_back(1);
      } else {
        t.positions_mm.push_back(vec3{nan, nan, nan});
        t.valid.push_back(0);
      }
    }
    ++t.frames;
  }
  info.data_rows = t.frames;
  if (info.declared_frames != t.frames) {
    t.warnings.push_back("NumFrames is " + std::to_string(info.declared_frames) + " but the file holds " +
                         std::to_string(t.frames) + " rows; using the rows");
  }
  return file;
}

result<std::string> write_trc(const trajectory& t) {
  const std::size_t markers = t.marker_count();
  if (t.positions_mm.size() != t.frames * markers || t.valid.size() != t.frames * markers) {
    return make_error("trajectory is inconsistent: sample count does not match frames x markers");
  }
  for (const auto& label : t.labels) {
    if (label.find_first_of("\t\r\n") != std::string::npos) {
      return make_error("label '" + label + "' holds a tab or line break; TRC cannot store it");
    }
  }
  // TRC states one unit, mm, for every column: a joint angle written there would read as mm.
  std::size_t model_outputs = 0;
  std::string first_model_output;
  for (std::size_t m = 0; m < markers; ++m) {
    if (!is_model_output(t.kind(m))) continue;
    if (model_outputs++ == 0) {
      first_model_output = t.labels[m] + ": " + std::string(to_string(t.kind(m))) + ", " + t.unit(m);
    }
  }
  if (model_outputs > 0) {
    return make_error("TRC holds marker positions only, and " + std::to_string(model_outputs) +
                      " of the " + std::to_string(markers) + " channels are model outputs (" +
                      first_model_output + (model_outputs > 1 ? ", ..." : "") +
                      "); write C3D or CSV, which keep their units, or leave them out");
  }
  std::string out;
  out.reserve(64 + t.frames * (16 + markers * 36));
  auto number = [&](double v) { detail::append_number(out, v); };
  out += "PathFileType\t4\t(X/Y/Z)\tknotstream.trc\n";
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  number(t.rate_hz);
  out += '\t';
  number(t.rate_hz);
  out += '\t' + std::to_string(t.frames) + '\t' + std::to_string(markers) + "\tmm\t";
  number(t.rate_hz);
  out += '\t' + std::to_string(t.first_frame) + '\t' + std::to_string(t.frames) + '\n';
  out += "Frame#\tTime";
  for (const auto& label : t.labels) out += '\t' + label + "\t\t";
  out += "\n\t";
  for (std::size_t m = 1; m <= markers; ++m) {
    const auto n = std::to_string(m);
    out += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  out += "\n\n";
  for (std::size_t fr = 0; fr < t.frames; ++fr) {
    out += std::to_string(t.first_frame + std::int64_t(fr));
    out += '\t';
    if (t.rate_hz > 0) number(double(fr) / t.rate_hz);
    for (std::size_t m = 0; m < markers; ++m) {
      const std::size_t i = fr * markers + m;
      const vec3 p = t.positions_mm[i];
      if (t.valid[i] != 0 && p.finite()) {
        out += '\t';
        number(p.x);
        out += '\t';
        number(p.y);
        out += '\t';
        number(p.z);
      } else {
        out += "\t\t\t";
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace knotstream::formats
