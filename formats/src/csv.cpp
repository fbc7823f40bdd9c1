#include "knotstream/formats/csv.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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

// RFC 4180 records over a text buffer, with the physical line each record starts on.
class record_reader {
 public:
  explicit record_reader(std::string_view text) : text_(text) {}

  /// The next record into `fields`; false at the end of the input. `blank` is set for an empty
  /// line. Errors: an unterminated quote, text after a closing quote, a quote in a bare field.
  result<bool> next(std::vector<std::string>& fields, bool& blank) {
    if (pos_ >= text_.size()) return false;
    start_ = pos_;
    start_line_ = line_;
    std::size_t n = 0;  // fields of this record; the strings of `fields` are reused
    bool any_quoted = false;
    while (true) {
      if (fields.size() <= n) fields.emplace_back();
      std::string& field = fields[n++];
      field.clear();
      if (pos_ < text_.size() && text_[pos_] == '"') {
        any_quoted = true;
        ++pos_;
        while (true) {
          const std::size_t q = text_.find('"', pos_);
          if (q == std::string_view::npos) {
            return fail("a quoted field never ends (its closing quote is missing)");
          }
          count_lines(pos_, q);
          field.append(text_.substr(pos_, q - pos_));
          pos_ = q + 1;
          if (pos_ < text_.size() && text_[pos_] == '"') {
            field += '"';
            ++pos_;
            continue;
          }
          break;
        }
        if (pos_ < text_.size() && text_[pos_] != ',' && text_[pos_] != '\n' &&
            !(text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n')) {
          return fail("text after the closing quote of field " + std::to_string(n));
        }
      } else {
        const std::size_t end = std::min(text_.find_first_of(",\n", pos_), text_.size());
        std::string_view bare = text_.substr(pos_, end - pos_);
        if ((end == text_.size() || text_[end] == '\n') && !bare.empty() && bare.back() == '\r') {
          bare.remove_suffix(1);
        }
        if (bare.find('"') != std::string_view::npos) {
          return fail("a quote inside the unquoted field " + std::to_string(n));
        }
        field.assign(bare);
        pos_ = end;
      }
      if (pos_ < text_.size() && text_[pos_] == '\r') ++pos_;  // before '\n' (checked above)
      if (pos_ >= text_.size()) break;
      const char sep = text_[pos_++];
      if (sep == '\n') {
        ++line_;
        break;
      }
    }
    fields.resize(n);
    blank = !any_quoted && n == 1 && fields[0].empty();
    return true;
  }

  /// The line the last record started on (1-based) and its byte offset.
  [[nodiscard]] std::size_t line() const { return start_line_; }
  [[nodiscard]] std::size_t offset() const { return start_; }

 private:
  void count_lines(std::size_t from, std::size_t to) {
    for (std::size_t i = from; i < to; ++i) line_ += text_[i] == '\n' ? 1 : 0;
  }
  error fail(const std::string& what) const {
    return make_error("CSV line " + std::to_string(start_line_) + ": " + what, start_);
  }

  std::string_view text_;
  std::size_t pos_ = 0, start_ = 0;
  std::size_t line_ = 1, start_line_ = 1;
};

// Half a unit in the last decimal place the cell is written with ("0.25": 0.005, "1e-07": 5e-8).
double half_unit(std::string_view cell) {
  cell = detail::trim(cell);
  const std::size_t e = cell.find_first_of("eE");
  const std::string_view mantissa = cell.substr(0, e);
  const std::size_t dot = mantissa.find('.');
  const int decimals = dot == std::string_view::npos ? 0 : int(mantissa.size() - dot - 1);
  int exponent = 0;
  if (e != std::string_view::npos) {
    if (auto v = detail::parse_number(cell.substr(e + 1)); v && std::abs(*v) < 400) exponent = int(*v);
  }
  return 0.5 * std::pow(10.0, double(exponent - decimals));
}

// The rate that puts row i at times[i] - times[0] = i / rate: first one that reproduces every
// time bit for bit (the writer's shortest decimals), else one within each cell's precision
// (a fixed number of decimals). Candidates: the integer, the float32 (C3D rates are float32)
// and the double nearest the first-to-last estimate, then that estimate's neighbours.
struct rate_fit {
  double rate_hz = 0;
  bool fits = false;
  std::size_t worst_row = 0;  // when it does not fit: the row furthest from i / rate
};

rate_fit fit_rate(const std::vector<double>& times, const std::vector<double>& half_units) {
  const std::size_t n = times.size();
  const double estimate = double(n - 1) / (times[n - 1] - times[0]);
  if (!std::isfinite(estimate)) return {};  // times a denormal apart: no usable rate
  std::vector<double> candidates;
  if (std::abs(std::round(estimate) - estimate) < 1e-6 * estimate) candidates.push_back(std::round(estimate));
  if (estimate < double(std::numeric_limits<float>::max())) candidates.push_back(double(float(estimate)));
  candidates.push_back(estimate);
  double up = estimate, down = estimate;
  for (int k = 0; k < 4; ++k) {
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    down = std::nextafter(down, 0.0);
    candidates.push_back(up);
    candidates.push_back(down);
  }
  auto offset = [&](std::size_t i, double rate) { return double(i) / rate - (times[i] - times[0]); };
  for (double c : candidates) {
    bool exact = true;
    for (std::size_t i = 0; i < n && exact; ++i) exact = offset(i, c) == 0;
    if (exact) return {c, true, 0};
  }
  // A first time of exactly 0 is exact whatever its digits ("0").
  const double first_slack = times[0] == 0 ? 0 : half_units[0];
  for (double c : candidates) {
    bool within = true;
    for (std::size_t i = 0; i < n && within; ++i) {
      const double ulps = 4 * std::numeric_limits<double>::epsilon() * std::abs(times[i]);
      const double slack = half_units[i] + first_slack + ulps;
      within = std::abs(offset(i, c)) <= slack;
    }
    if (within) return {c, true, 0};
  }
  rate_fit best{estimate, false, 0};
  double worst = -1;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(offset(i, estimate)) > worst) {
      worst = std::abs(offset(i, estimate));
      best.worst_row = i;
    }
  }
  return best;
}

// A model output's column: `<label>_x (<kind> <unit>)`, or `(<kind>)` without a unit.
std::string column_name(const trajectory& t, std::size_t c, const char* axis) {
  std::string name = t.labels[c] + axis;
  if (!is_model_output(t.kind(c))) return name;
  name += " (";
  name += to_string(t.kind(c));
  if (!t.unit(c).empty()) name += ' ' + t.unit(c);
  return name + ')';
}

// One channel's three header cells: `<label>_x`, `_y`, `_z` (a marker in mm), or those with a
// model output's ` (<kind> <unit>)`. False when they are neither.
struct channel_columns {
  std::string label;
  channel_kind kind = channel_kind::marker;
  std::string unit = "mm";
};

bool parse_columns(const std::string& x, const std::string& y, const std::string& z,
                   channel_columns& out) {
  auto ends_with = [](const std::string& s, std::string_view tail) {
    return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (ends_with(x, "_x")) {
    const std::string label = x.substr(0, x.size() - 2);
    if (y == label + "_y" && z == label + "_z") {
      out = {label, channel_kind::marker, "mm"};
      return true;
    }
  }
  if (!ends_with(x, ")")) return false;
  // The label may hold "_x (" itself: try every place the annotation could start.
  for (std::size_t at = x.find("_x ("); at != std::string::npos; at = x.find("_x (", at + 1)) {
    const std::string label = x.substr(0, at);
    const std::string note = x.substr(at + 4, x.size() - at - 5);
    if (y != label + "_y (" + note + ")" || z != label + "_z (" + note + ")") continue;
    const std::size_t space = note.find(' ');
    const auto kind = parse_channel_kind(std::string_view(note).substr(0, space));
    if (!kind || !is_model_output(*kind)) continue;
    out = {label, *kind, space == std::string::npos ? std::string() : note.substr(space + 1)};
    return true;
  }
  return false;
}

std::string number_text(double v) {
  std::string s;
  detail::append_number(s, v);
  return s;
}

}  // namespace

result<trajectory> read_csv(std::string_view text, const csv_read_options& options) {
  if (detail::trim(text).empty()) return make_error("empty input: not a CSV file (no header line)", 0);
  record_reader reader(text);
  std::vector<std::string> f;
  bool blank = false;
  auto at_line = [&](const std::string& what) {
    return make_error("CSV line " + std::to_string(reader.line()) + ": " + what, reader.offset());
  };

  // Header: frame, time_s, then <label>_x, <label>_y, <label>_z per marker.
  do {
    auto r = reader.next(f, blank);
    if (!r) return r.err();
    if (!*r) return make_error("empty input: not a CSV file (no header line)", 0);
  } while (blank);
  if (f.size() < 2 || !detail::iequals(detail::trim(f[0]), "frame") ||
      !detail::iequals(detail::trim(f[1]), "time_s")) {
    return at_line("the header must start with the columns frame,time_s (the layout knotstream "
                   "writes)");
  }
  if ((f.size() - 2) % 3 != 0) {
    return at_line("the header has " + std::to_string(f.size() - 2) +
                   " columns after frame,time_s; markers take three each (_x, _y, _z)");
  }
  trajectory t;
  t.original_units = "mm";
  const std::size_t columns = f.size();
  const std::vector<std::string> header = f;
  bool any_model_output = false;
  for (std::size_t c = 2; c < columns; c += 3) {
    channel_columns ch;
    if (!parse_columns(f[c], f[c + 1], f[c + 2], ch)) {
      return at_line("columns " + std::to_string(c + 1) + " to " + std::to_string(c + 3) + " ('" +
                     f[c] + "', '" + f[c + 1] + "', '" + f[c + 2] +
                     "') are not <label>_x, <label>_y, <label>_z (with ' (<kind> <unit>)' for a "
                     "model output)");
    }
    t.labels.push_back(ch.label);
    t.kinds.push_back(ch.kind);
    t.units.push_back(ch.unit);
    any_model_output = any_model_output || is_model_output(ch.kind);
  }
  if (!any_model_output) {  // every channel a marker: the trajectory says so with no lists
    t.kinds.clear();
    t.units.clear();
  }
  const std::size_t markers = t.labels.size();

  // Rows.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> times, half_units;
  bool timed = false;
  std::int64_t previous_frame = 0;
  while (true) {
    auto r = reader.next(f, blank);
    if (!r) return r.err();
    if (!*r) break;
    if (blank) continue;
    if (f.size() != columns) {
      return at_line(std::to_string(f.size()) + " fields, but the header has " + std::to_string(columns));
    }
    const auto frame_no = detail::parse_number(f[0]);
    if (!frame_no || !std::isfinite(*frame_no) || std::abs(*frame_no) > 9.0e15 ||
        *frame_no != std::floor(*frame_no)) {
      return at_line("frame '" + f[0] + "' is not an integer");
    }
    const auto frame = std::int64_t(*frame_no);
    if (t.frames == 0) {
      t.first_frame = frame;
    } else if (frame != previous_frame + 1) {
      return at_line("frame " + std::to_string(frame) + " does not follow frame " +
                     std::to_string(previous_frame) + " (frames must increase by 1)");
    }
    previous_frame = frame;
    const bool has_time = !detail::trim(f[1]).empty();
    if (t.frames == 0) timed = has_time;
    if (has_time != timed) {
      return at_line(has_time ? "time_s is set, but the first row's is empty"
                              : "time_s is empty, but the first row's is set");
    }
    if (timed) {
      const auto time = detail::parse_number(f[1]);
      if (!time || !std::isfinite(*time)) return at_line("time_s '" + f[1] + "' is not a number");
      if (!times.empty() && !(*time > times.back())) {
        return at_line("time_s " + f[1] + " is not after the previous row's " + number_text(times.back()) +
                       " (time must increase)");
      }
      times.push_back(*time);
      half_units.push_back(half_unit(f[1]));
    }
    for (std::size_t m = 0; m < markers; ++m) {
      double c[3];
      int present = 0;
      for (std::size_t a = 0; a < 3; ++a) {
        const std::string& cell = f[2 + 3 * m + a];
        c[a] = nan;
        if (detail::trim(cell).empty()) continue;
        const auto v = detail::parse_number(cell);
        if (!v) {
          return at_line("column " + std::to_string(3 + 3 * m + a) + " (" + header[2 + 3 * m + a] + "): '" +
                         cell + "' is not a number");
        }
        if (std::isnan(*v)) continue;  // NaN: missing, as an empty cell
        if (!std::isfinite(*v)) {
          return at_line("column " + std::to_string(3 + 3 * m + a) + " (" + header[2 + 3 * m + a] + "): '" +
                         cell + "' is not a finite number");
        }
        c[a] = *v;
        ++present;
      }
      if (present != 0 && present != 3) {
        return at_line("marker '" + t.labels[m] + "' has " + std::to_string(present) +
                       " of its 3 coordinates (a sample is all three, or all empty)");
      }
      t.positions_mm.push_back(present == 3 ? vec3{c[0], c[1], c[2]} : vec3{nan, nan, nan});
      t.valid.push_back(present == 3 ? 1 : 0);
    }
    ++t.frames;
  }

  // Rate: the time column's, or the caller's.
  double from_times = 0;
  if (times.size() >= 2) {
    const rate_fit fit = fit_rate(times, half_units);
    from_times = fit.rate_hz;
    if (!fit.fits && fit.rate_hz > 0) {
      t.warnings.push_back("time_s is not uniform: row " + std::to_string(fit.worst_row + 1) + " is at " +
                           number_text(times[fit.worst_row]) + " s, " + number_text(fit.rate_hz) +
                           " Hz (from the first and last rows) puts it at " +
                           number_text(times[0] + double(fit.worst_row) / fit.rate_hz) +
                           " s; the frames are taken as evenly spaced");
    }
    if (times[0] != 0) {
      t.warnings.push_back("time_s starts at " + number_text(times[0]) +
                           " s, not 0; times are taken from the first row");
    }
  }
  if (options.rate_hz > 0) {
    t.rate_hz = options.rate_hz;
    if (from_times > 0 && from_times != options.rate_hz) {
      t.warnings.push_back("the time column gives " + number_text(from_times) + " Hz; using the " +
                           number_text(options.rate_hz) + " Hz asked for");
    }
  } else {
    t.rate_hz = from_times;
    if (t.rate_hz == 0 && t.frames > 0) {
      t.warnings.push_back(!timed             ? "time_s is empty: rate unknown"
                           : times.size() < 2 ? "a single row: the time column gives no rate; rate unknown"
                                              : "the time column gives no usable rate; rate unknown");
    }
  }
  return t;
}

std::string write_csv(const trajectory& t) {
  const std::size_t markers = t.marker_count();
  std::string out;
  out.reserve(32 + markers * 24 + t.frames * (16 + markers * 36));
  out += "frame,time_s";
  for (std::size_t c = 0; c < markers; ++c) {
    for (const char* axis : {"_x", "_y", "_z"}) {
      out += ',';
      append_field(out, column_name(t, c, axis));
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
