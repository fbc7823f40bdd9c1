// C3D writer: Intel processor, float or int16 storage, point data only, c3d.org block layout.
#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "knotstream/formats/c3d.hpp"
#include "units.hpp"

namespace knotstream::formats {
namespace {

constexpr std::size_t k_block = 512;
// A record's forward link is a signed 16-bit offset: keep every record well under 32 KiB.
constexpr std::size_t k_max_record = 32000;

void put_u16(std::vector<std::uint8_t>& out, std::size_t at, std::uint16_t v) {
  out[at] = std::uint8_t(v & 0xFF);
  out[at + 1] = std::uint8_t(v >> 8);
}
void put_f32(std::vector<std::uint8_t>& out, std::size_t at, float v) {
  const auto bits = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out[at + std::size_t(i)] = std::uint8_t(bits >> (8 * i));
}
void append_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(std::uint8_t(v & 0xFF));
  out.push_back(std::uint8_t(v >> 8));
}
void append_f32(std::vector<std::uint8_t>& out, float v) {
  const auto bits = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(bits >> (8 * i)));
}

// Builds the group/parameter chain; each record's link is patched when the next one starts.
class parameter_section {
 public:
  void group(std::int8_t id, const std::string& name, const std::string& description) {
    begin(-id, name);
    out_.push_back(std::uint8_t(description.size()));
    out_.insert(out_.end(), description.begin(), description.end());
  }
  void int16s(std::int8_t group, const std::string& name, const std::vector<std::uint16_t>& v,
              bool scalar = false) {
    begin(group, name);
    out_.push_back(2);
    dims(scalar ? std::vector<std::size_t>{} : std::vector<std::size_t>{v.size()});
    for (auto x : v) append_u16(out_, x);
    no_description();
  }
  void float1(std::int8_t group, const std::string& name, float v) {
    begin(group, name);
    out_.push_back(4);
    dims({});
    append_f32(out_, v);
    no_description();
  }
  void text(std::int8_t group, const std::string& name, const std::string& s) {
    begin(group, name);
    out_.push_back(0xFF);  // -1: character
    dims({std::max<std::size_t>(s.size(), 1)});
    out_.insert(out_.end(), s.begin(), s.end());
    if (s.empty()) out_.push_back(' ');
    no_description();
  }
  // A 2-D character array: `width` characters per string, space-padded.
  void texts(std::int8_t group, const std::string& name, const std::vector<std::string>& v,
             std::size_t width) {
    begin(group, name);
    out_.push_back(0xFF);
    dims({width, v.size()});
    for (const auto& s : v) {
      out_.insert(out_.end(), s.begin(), s.end());
      out_.insert(out_.end(), width - s.size(), ' ');
    }
    no_description();
  }
  // Close the chain: the last record links with 0.
  std::vector<std::uint8_t> finish() {
    if (last_link_ != 0) put_u16(out_, last_link_, 0);
    return std::move(out_);
  }
  [[nodiscard]] std::size_t size() const { return out_.size(); }

 private:
  void begin(int id, const std::string& name) {
    const std::size_t start = out_.size();
    if (last_link_ != 0) put_u16(out_, last_link_, std::uint16_t(start - last_link_));
    out_.push_back(std::uint8_t(name.size()));
    out_.push_back(std::uint8_t(static_cast<std::int8_t>(id)));
    out_.insert(out_.end(), name.begin(), name.end());
    last_link_ = out_.size();
    append_u16(out_, 0);
  }
  void dims(const std::vector<std::size_t>& d) {
    out_.push_back(std::uint8_t(d.size()));
    for (auto x : d) out_.push_back(std::uint8_t(x));
  }
  void no_description() { out_.push_back(0); }

  // The chain starts after the 4-byte section prefix, so no link ever sits at 0.
  std::vector<std::uint8_t> out_{0x01, 0x50, 0x00, 84};
  std::size_t last_link_ = 0;
};

// ---- write_c3d's steps -------------------------------------------------------------------------

// Refuses a trajectory C3D cannot hold; returns the label width (the longest label, at least 1).
result<std::size_t> check_writable(const trajectory& t) {
  const std::size_t points = t.marker_count();
  const std::size_t frames = t.frames;
  if (t.positions_mm.size() != frames * points || t.valid.size() != frames * points) {
    return make_error("trajectory is inconsistent: " + std::to_string(frames) + " frames x " +
                      std::to_string(points) + " markers but " +
                      std::to_string(t.positions_mm.size()) + " positions");
  }
  if (points > 65535) return make_error("C3D holds at most 65535 points, not " + std::to_string(points));
  if (t.first_frame < 0 || t.first_frame > 0xFFFFFFFFLL) {
    return make_error("first frame " + std::to_string(t.first_frame) +
                      " cannot be stored in C3D (0 .. 4294967295)");
  }
  if (frames > 0 && std::uint64_t(t.first_frame) + frames - 1 > 0xFFFFFFFFULL) {
    return make_error("last frame number exceeds the 32-bit TRIAL fields");
  }
  std::size_t width = 1;
  for (const auto& l : t.labels) {
    if (l.size() > 255) return make_error("label longer than 255 bytes: " + l.substr(0, 40) + "...");
    width = std::max(width, l.size());
  }
  return width;
}

// POINT:SCALE: -1 for float storage; for int16 the options' scale, or (0) the finest that fits
// the largest coordinate in file units.
result<float> choose_scale(const trajectory& t, const c3d_write_options& options, double from_mm) {
  if (options.storage == c3d_storage::float32) return -1.0F;
  double s = options.int16_scale;
  if (!(s >= 0) || !std::isfinite(s)) return make_error("int16 scale must be finite and > 0");
  if (s == 0) {
    double max_abs = 0;
    for (std::size_t i = 0; i < t.positions_mm.size(); ++i) {
      if (!t.valid[i]) continue;
      const auto& p = t.positions_mm[i];
      max_abs = std::max({max_abs, std::abs(p.x / from_mm), std::abs(p.y / from_mm),
                          std::abs(p.z / from_mm)});
    }
    s = max_abs > 0 ? max_abs / 32000.0 : 1.0;
  }
  const float scale = float(s);
  if (!(scale > 0)) return make_error("int16 scale underflows float32");
  return scale;
}

// Everything the header and the parameter section state about the file.
struct file_fields {
  std::size_t points = 0;
  std::size_t frames = 0;
  std::size_t label_width = 1;
  bool is_float = true;   // float32 storage (POINT:SCALE < 0), else int16
  float scale = -1.0F;
  float rate = 0;
  std::uint64_t first = 1;  // frame numbers of the first and last frame (1 and 0 when empty)
  std::uint64_t last = 0;
  std::string units;
};

// The group/parameter chain stating `data_start` as POINT:DATA_START (its 4-byte prefix
// included, not yet padded to blocks).
std::vector<std::uint8_t> parameter_chain(const trajectory& t, const file_fields& f,
                                          std::uint16_t data_start) {
  // Labels: chunks of at most 255 (a dimension is one byte), and small enough records.
  const std::size_t per_chunk =
      std::min<std::size_t>(255, std::max<std::size_t>(1, k_max_record / f.label_width));
  const std::uint16_t frames16 = std::uint16_t(std::min<std::uint64_t>(f.frames, 65535));
  parameter_section ps;
  ps.group(1, "POINT", "3-D point parameters");
  ps.int16s(1, "USED", {std::uint16_t(f.points)}, true);
  ps.float1(1, "SCALE", f.scale);
  ps.float1(1, "RATE", f.rate);
  ps.int16s(1, "DATA_START", {data_start}, true);
  ps.int16s(1, "FRAMES", {frames16}, true);
  ps.text(1, "UNITS", f.units);
  for (std::size_t c = 0, i = 0; i < f.points || c == 0; ++c) {
    const std::size_t n = std::min(per_chunk, f.points - i);
    std::vector<std::string> chunk(t.labels.begin() + std::ptrdiff_t(i),
                                   t.labels.begin() + std::ptrdiff_t(i + n));
    ps.texts(1, c == 0 ? "LABELS" : "LABELS" + std::to_string(c + 1), chunk, f.label_width);
    i += n;
    if (f.points == 0) break;
  }
  ps.group(2, "ANALOG", "Analog data parameters");
  ps.int16s(2, "USED", {0}, true);
  ps.float1(2, "RATE", f.rate);
  ps.float1(2, "GEN_SCALE", 1.0F);
  ps.group(3, "TRIAL", "Trial information");
  ps.int16s(3, "ACTUAL_START_FIELD", {std::uint16_t(f.first & 0xFFFF), std::uint16_t(f.first >> 16)});
  ps.int16s(3, "ACTUAL_END_FIELD", {std::uint16_t(f.last & 0xFFFF), std::uint16_t(f.last >> 16)});
  ps.float1(3, "CAMERA_RATE", f.rate);
  ps.group(4, "MANUFACTURER", "Software that wrote this file");
  ps.text(4, "COMPANY", "knotstream");
  ps.text(4, "SOFTWARE", "knotstream formats");
  return ps.finish();
}

// The parameter section padded to whole blocks, with its block count in byte 2. Its length
// decides DATA_START, which the section holds: built once to measure, then for real.
result<std::vector<std::uint8_t>> parameter_blocks(const trajectory& t, const file_fields& f,
                                                   std::uint16_t& data_start) {
  const std::size_t section_blocks = (parameter_chain(t, f, 0).size() + k_block - 1) / k_block;
  if (section_blocks > 255) {
    return make_error("parameter section would need " + std::to_string(section_blocks) +
                      " blocks; C3D allows 255");
  }
  data_start = std::uint16_t(2 + section_blocks);
  std::vector<std::uint8_t> params = parameter_chain(t, f, data_start);
  params[2] = std::uint8_t(section_blocks);
  params.resize(section_blocks * k_block, 0);
  return params;
}

// The 512-byte header block (parameter section at block 2).
void write_header(std::vector<std::uint8_t>& out, const file_fields& f, std::uint16_t data_start) {
  out[0] = 2;
  out[1] = 0x50;
  put_u16(out, 2, std::uint16_t(f.points));
  put_u16(out, 4, 0);
  put_u16(out, 6, std::uint16_t(std::min<std::uint64_t>(f.first, 65535)));
  put_u16(out, 8, std::uint16_t(std::min<std::uint64_t>(f.last, 65535)));
  put_u16(out, 10, 0);
  put_f32(out, 12, f.scale);
  put_u16(out, 16, data_start);
  put_u16(out, 18, 0);
  put_f32(out, 20, f.rate);
  put_u16(out, 298, 12345);  // c3d.org: the key that says event labels are 4 characters
}

// Point data, frame by frame: x, y, z and the residual word (-1: invalid, written as zeros).
result<void> append_samples(std::vector<std::uint8_t>& out, const trajectory& t,
                            const file_fields& f, double from_mm) {
  for (std::size_t fr = 0; fr < f.frames; ++fr) {
    for (std::size_t m = 0; m < f.points; ++m) {
      const std::size_t i = fr * f.points + m;
      const vec3 p = t.positions_mm[i];
      const bool valid = t.valid[i] != 0 && p.finite();
      const double x = valid ? p.x / from_mm : 0, y = valid ? p.y / from_mm : 0,
                   z = valid ? p.z / from_mm : 0;
      if (f.is_float) {
        append_f32(out, float(x));
        append_f32(out, float(y));
        append_f32(out, float(z));
        append_f32(out, valid ? 0.0F : -1.0F);
      } else {
        for (double v : {x, y, z}) {
          const double k = std::nearbyint(v / double(f.scale));
          if (!(std::abs(k) <= 32767)) {
            return make_error("value " + std::to_string(v) + " " + f.units + " at frame index " +
                              std::to_string(fr) + ", marker " + t.labels[m] +
                              " does not fit int16 with scale " + std::to_string(f.scale));
          }
          append_u16(out, std::uint16_t(static_cast<std::int16_t>(k)));
        }
        append_u16(out, valid ? 0 : 0xFFFF);
      }
    }
  }
  return {};
}

}  // namespace

result<std::vector<std::uint8_t>> write_c3d(const trajectory& t, const c3d_write_options& options) {
  auto width = check_writable(t);
  if (!width) return width.err();
  file_fields f;
  f.points = t.marker_count();
  f.frames = t.frames;
  f.label_width = *width;

  // Values go in the trajectory's own units when they are a known length unit, so that a file
  // read from metres is written back in metres with the same float32 values.
  const auto unit_mm = detail::mm_per_unit(t.original_units);
  const double from_mm = unit_mm ? *unit_mm : 1.0;
  f.units = std::string(detail::trim(t.original_units));
  if (f.units.empty()) f.units = "mm";

  auto scale = choose_scale(t, options, from_mm);
  if (!scale) return scale.err();
  f.is_float = options.storage == c3d_storage::float32;
  f.scale = *scale;
  f.rate = float(t.rate_hz);
  f.first = f.frames == 0 ? 1 : std::uint64_t(t.first_frame);
  f.last = f.frames == 0 ? 0 : f.first + f.frames - 1;

  std::uint16_t data_start = 0;
  auto params = parameter_blocks(t, f, data_start);
  if (!params) return params.err();

  const std::size_t word = f.is_float ? 4 : 2;
  const std::size_t data_bytes = f.frames * f.points * 4 * word;
  std::vector<std::uint8_t> out(k_block, 0);
  out.reserve(k_block + params->size() + data_bytes + k_block);
  write_header(out, f, data_start);
  out.insert(out.end(), params->begin(), params->end());
  if (auto r = append_samples(out, t, f, from_mm); !r) return r.err();
  out.resize((out.size() + k_block - 1) / k_block * k_block, 0);
  return out;
}

}  // namespace knotstream::formats
