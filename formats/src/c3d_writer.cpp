// C3D writer: Intel processor, float or int16 storage, points and analog, c3d.org block layout.
// A kept parameter section (trajectory::parameters) is parsed with the reader's parser and its
// groups written again, but for the parameters that describe the data, which come from the
// trajectory.
#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <string_view>

#include "c3d_parameters.hpp"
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
  void floats(std::int8_t group, const std::string& name, const std::vector<float>& v) {
    begin(group, name);
    out_.push_back(4);
    dims(std::vector<std::size_t>{v.size()});
    for (auto x : v) append_f32(out_, x);
    no_description();
  }
  // A parameter as another file stored it: its type, dimensions, elements and description.
  void kept(std::int8_t group, const c3d_parameter& p) {
    begin(group, p.name);
    out_.push_back(std::uint8_t(static_cast<std::int8_t>(p.type)));
    out_.push_back(std::uint8_t(p.dims.size()));
    out_.insert(out_.end(), p.dims.begin(), p.dims.end());
    if (p.type == c3d_parameter_type::character) {
      out_.insert(out_.end(), p.characters.begin(), p.characters.end());
    } else {
      for (double v : p.numbers) {
        switch (p.type) {
          case c3d_parameter_type::byte: out_.push_back(std::uint8_t(v)); break;
          case c3d_parameter_type::int16:
            append_u16(out_, std::uint16_t(static_cast<std::int16_t>(v)));
            break;
          default: append_f32(out_, float(v)); break;
        }
      }
    }
    description(p.description);
  }
  // The group records' descriptions are the source's when kept.
  void description(const std::string& d) {
    out_.push_back(std::uint8_t(std::min<std::size_t>(d.size(), 255)));
    out_.insert(out_.end(), d.begin(), d.begin() + std::ptrdiff_t(std::min<std::size_t>(d.size(), 255)));
  }
  // True when a record was longer than its 16-bit forward link can span.
  [[nodiscard]] bool overlong() const { return overlong_; }
  // Close the chain: the last record links with 0.
  std::vector<std::uint8_t> finish() {
    if (last_link_ != 0) put_u16(out_, last_link_, 0);
    return std::move(out_);
  }
  [[nodiscard]] std::size_t size() const { return out_.size(); }

 private:
  void begin(int id, const std::string& name) {
    const std::size_t start = out_.size();
    if (last_link_ != 0) {
      if (start - last_link_ > 32767) overlong_ = true;
      put_u16(out_, last_link_, std::uint16_t(start - last_link_));
    }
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
  bool overlong_ = false;
};

// ---- what the writer computes and what it keeps ----------------------------------------------

// `name` is `base` or `base` followed by a number ("LABELS", "LABELS2", ...), case-insensitive.
bool is_numbered(std::string_view name, std::string_view base) {
  if (name.size() < base.size() || !detail::iequals(name.substr(0, base.size()), base)) return false;
  return std::all_of(name.begin() + std::ptrdiff_t(base.size()), name.end(),
                     [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
}

// The parameters that describe the data: written from the trajectory, never kept. (The
// model-output units of kinds the trajectory has are computed too: model_plan.)
bool is_computed(std::string_view group, std::string_view name) {
  if (detail::iequals(group, "POINT")) {
    for (const char* n : {"USED", "FRAMES", "DATA_START", "SCALE", "RATE", "UNITS"}) {
      if (detail::iequals(name, n)) return true;
    }
    for (const auto& list : detail::k_c3d_model_lists) {
      if (detail::iequals(name, list.list)) return true;
    }
    return is_numbered(name, "LABELS") || is_numbered(name, "DESCRIPTIONS");
  }
  if (detail::iequals(group, "ANALOG")) {
    for (const char* n : {"USED", "RATE", "GEN_SCALE", "FORMAT"}) {
      if (detail::iequals(name, n)) return true;
    }
    for (const char* base : {"LABELS", "DESCRIPTIONS", "UNITS", "SCALE", "OFFSET"}) {
      if (is_numbered(name, base)) return true;
    }
    return false;
  }
  if (detail::iequals(group, "TRIAL")) {
    return detail::iequals(name, "ACTUAL_START_FIELD") || detail::iequals(name, "ACTUAL_END_FIELD");
  }
  return false;
}

// A group of the written file: its own records first (written by the caller), then the kept ones.
struct kept_group {
  std::string name;
  std::string description;
  std::vector<const c3d_parameter*> parameters;  // kept, in source order, names unique

  [[nodiscard]] const c3d_parameter* find(std::string_view n) const {
    for (const auto* p : parameters) {
      if (detail::iequals(p->name, n)) return p;
    }
    return nullptr;
  }
};

// The kept section's groups, merged by name (a group stored twice becomes one), POINT, ANALOG and
// TRIAL first, without the computed parameters. POINT:DESCRIPTIONS* are kept when the trajectory's
// labels are the section's POINT:LABELS*, which they describe.
std::vector<kept_group> kept_groups(const std::vector<c3d_group>& source, const trajectory& t) {
  std::vector<kept_group> out = {{"POINT", "3-D point parameters", {}},
                                 {"ANALOG", "Analog data parameters", {}},
                                 {"TRIAL", "Trial information", {}}};
  std::vector<std::string> source_labels;
  for (int i = 1;; ++i) {
    const std::string n = i == 1 ? "LABELS" : "LABELS" + std::to_string(i);
    const c3d_parameter* p = nullptr;
    for (const auto& g : source) {
      if (!detail::iequals(g.name, "POINT")) continue;
      if ((p = g.find(n)) != nullptr) break;
    }
    if (p == nullptr || p->strings.empty()) break;
    source_labels.insert(source_labels.end(), p->strings.begin(), p->strings.end());
  }
  source_labels.resize(std::min(source_labels.size(), t.labels.size()));
  const bool same_labels = source_labels == t.labels;
  bool has_description[3] = {false, false, false};
  for (const auto& g : source) {
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const kept_group& k) { return detail::iequals(k.name, g.name); });
    if (it == out.end()) {
      out.push_back({g.name, g.description, {}});
      it = out.end() - 1;
    } else if (const auto k = std::size_t(it - out.begin()); k < 3 && !has_description[k]) {
      it->description = g.description;  // the first stored description of POINT, ANALOG, TRIAL
      has_description[k] = true;
    }
    for (const auto& p : g.parameters) {
      if (is_computed(g.name, p.name)) {
        const bool point_descriptions = detail::iequals(g.name, "POINT") &&
                                        is_numbered(p.name, "DESCRIPTIONS");
        if (!point_descriptions || !same_labels) continue;
      }
      if (it->find(p.name) == nullptr) it->parameters.push_back(&p);
    }
  }
  return out;
}

// The model-output lists (POINT:ANGLES, ...) and their units, from the trajectory's kinds.
struct model_list_out {
  const detail::c3d_model_list* list;
  std::vector<std::string> labels;
  std::string unit;
};

result<std::vector<model_list_out>> model_plan(const trajectory& t) {
  std::vector<model_list_out> out;
  if (t.kinds.empty()) return out;
  for (std::size_t c = 0; c < t.marker_count(); ++c) {
    const channel_kind k = t.kind(c);
    if (!is_model_output(k)) continue;
    const auto* list = std::find_if(std::begin(detail::k_c3d_model_lists),
                                    std::end(detail::k_c3d_model_lists),
                                    [&](const detail::c3d_model_list& l) { return l.kind == k; });
    if (list == std::end(detail::k_c3d_model_lists)) {
      return make_error("channel " + t.labels[c] + " is of kind " + std::string(to_string(k)) +
                        ", which C3D cannot list");
    }
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const model_list_out& m) { return m.list == list; });
    if (it == out.end()) {
      out.push_back({list, {}, t.unit(c)});
      it = out.end() - 1;
    } else if (it->unit != t.unit(c)) {
      return make_error("model outputs of kind " + std::string(to_string(k)) + " have units '" +
                        it->unit + "' and '" + t.unit(c) + "' (" + t.labels[c] +
                        "); C3D states one unit per kind (POINT:" +
                        std::string(list->units_parameter) + ")");
    }
    it->labels.push_back(t.labels[c]);
  }
  return out;
}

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
  if ((!t.kinds.empty() && t.kinds.size() != points) || (!t.units.empty() && t.units.size() != points)) {
    return make_error("trajectory is inconsistent: " + std::to_string(points) + " channels but " +
                      std::to_string(t.kinds.size()) + " kinds and " +
                      std::to_string(t.units.size()) + " units");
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
  for (const auto& u : t.units) {
    if (u.size() > 255) return make_error("unit longer than 255 bytes: " + u.substr(0, 40) + "...");
  }
  return width;
}

// Refuses analog channels C3D cannot hold.
result<void> check_analog(const analog_set& a, std::size_t frames) {
  const std::size_t channels = a.channel_count();
  if (channels == 0) {
    if (!a.stored.empty()) return make_error("analog data without analog channels");
    return {};
  }
  auto sized = [&](std::size_t n) { return n == channels; };
  if (!sized(a.scale.size()) || !sized(a.offset.size()) ||
      !(a.descriptions.empty() || sized(a.descriptions.size())) ||
      !(a.units.empty() || sized(a.units.size()))) {
    return make_error("analog set is inconsistent: " + std::to_string(channels) + " labels, " +
                      std::to_string(a.scale.size()) + " scales, " +
                      std::to_string(a.offset.size()) + " offsets");
  }
  if (a.samples_per_frame == 0 || std::uint64_t(a.samples_per_frame) * channels > 65535) {
    return make_error("C3D holds at most 65535 analog values per frame, not " +
                      std::to_string(a.samples_per_frame) + " samples of " +
                      std::to_string(channels) + " channels");
  }
  if (a.stored.size() != frames * a.samples_per_frame * channels) {
    return make_error("analog set holds " + std::to_string(a.stored.size()) + " values, not " +
                      std::to_string(frames) + " frames x " + std::to_string(a.samples_per_frame) +
                      " samples x " + std::to_string(channels) + " channels");
  }
  if (!(a.rate_hz > 0) || !std::isfinite(a.rate_hz) || !std::isfinite(a.general_scale)) {
    return make_error("analog rate must be finite and > 0, general scale finite");
  }
  for (std::size_t c = 0; c < channels; ++c) {
    if (!std::isfinite(a.scale[c]) || !std::isfinite(a.offset[c])) {
      return make_error("analog channel " + a.labels[c] + " has a non-finite scale or offset");
    }
    for (const auto* s : {&a.labels[c], a.descriptions.empty() ? nullptr : &a.descriptions[c],
                          a.units.empty() ? nullptr : &a.units[c]}) {
      if (s != nullptr && s->size() > 255) {
        return make_error("analog text longer than 255 bytes: " + s->substr(0, 40) + "...");
      }
    }
  }
  return {};
}

// POINT:SCALE: -1 for float storage; for int16 the options' scale, or (0) the finest that fits
// the largest coordinate in file units.
result<float> choose_scale(const trajectory& t, const c3d_write_options& options,
                           const std::vector<double>& from_unit) {
  if (options.storage == c3d_storage::float32) return -1.0F;
  double s = options.int16_scale;
  if (!(s >= 0) || !std::isfinite(s)) return make_error("int16 scale must be finite and > 0");
  if (s == 0) {
    double max_abs = 0;
    const std::size_t points = t.marker_count();
    for (std::size_t i = 0; i < t.positions_mm.size(); ++i) {
      if (!t.valid[i]) continue;
      const auto& p = t.positions_mm[i];
      const double k = from_unit[i % points];
      max_abs = std::max({max_abs, std::abs(p.x / k), std::abs(p.y / k), std::abs(p.z / k)});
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
  std::vector<double> from_unit;  // per channel: file units per trajectory unit (1/mm or 1)
  std::vector<model_list_out> model_lists;
  std::size_t analog_channels = 0;
  std::size_t analog_words = 0;  // per frame: channels x samples per frame
  bool analog_unsigned = false;  // ANALOG:FORMAT "UNSIGNED"
  std::vector<kept_group> groups;  // POINT, ANALOG, TRIAL, then the kept section's others
  bool kept_manufacturer = false;
};

// The longest string of `v`, at least 1.
std::size_t width_of(const std::vector<std::string>& v) {
  std::size_t w = 1;
  for (const auto& s : v) w = std::max(w, s.size());
  return w;
}

// A list of strings as NAME, NAME2, ...: chunks of at most 255 (a dimension is one byte) and
// small enough records. At least one record (an empty NAME) when `v` is empty.
void texts_continued(parameter_section& ps, std::int8_t group, const std::string& name,
                     const std::vector<std::string>& v) {
  const std::size_t width = width_of(v);
  const std::size_t per_chunk = std::min<std::size_t>(255, std::max<std::size_t>(1, k_max_record / width));
  std::size_t i = 0;
  for (std::size_t c = 0; c == 0 || i < v.size(); ++c) {
    const std::size_t n = std::min(per_chunk, v.size() - i);
    std::vector<std::string> chunk(v.begin() + std::ptrdiff_t(i), v.begin() + std::ptrdiff_t(i + n));
    ps.texts(group, c == 0 ? name : name + std::to_string(c + 1), chunk, width);
    i += n;
  }
}

void floats_continued(parameter_section& ps, std::int8_t group, const std::string& name,
                      const std::vector<double>& v) {
  for (std::size_t c = 0, i = 0; i < v.size(); ++c, i += 255) {
    std::vector<float> chunk;
    for (std::size_t k = i; k < std::min(v.size(), i + 255); ++k) chunk.push_back(float(v[k]));
    ps.floats(group, c == 0 ? name : name + std::to_string(c + 1), chunk);
  }
}

// ANALOG:OFFSET: int16 words when every offset is an integer the words can hold (unsigned
// ones up to 65535), else floats.
void offsets_continued(parameter_section& ps, std::int8_t group, const std::vector<double>& v,
                       bool is_unsigned) {
  const bool words = std::all_of(v.begin(), v.end(), [&](double o) {
    return o == std::nearbyint(o) && o >= (is_unsigned ? 0 : -32768) && o <= (is_unsigned ? 65535 : 32767);
  });
  if (!words) {
    floats_continued(ps, group, "OFFSET", v);
    return;
  }
  for (std::size_t c = 0, i = 0; i < v.size(); ++c, i += 255) {
    std::vector<std::uint16_t> chunk;
    for (std::size_t k = i; k < std::min(v.size(), i + 255); ++k) {
      chunk.push_back(std::uint16_t(std::int32_t(v[k]) & 0xFFFF));
    }
    ps.int16s(group, c == 0 ? "OFFSET" : "OFFSET" + std::to_string(c + 1), chunk);
  }
}

// The group/parameter chain stating `data_start` as POINT:DATA_START (its 4-byte prefix
// included, not yet padded to blocks).
result<std::vector<std::uint8_t>> parameter_chain(const trajectory& t, const file_fields& f,
                                                  std::uint16_t data_start) {
  const std::uint16_t frames16 = std::uint16_t(std::min<std::uint64_t>(f.frames, 65535));
  parameter_section ps;
  auto kept = [&](std::int8_t id) {
    for (const auto* p : f.groups[std::size_t(id - 1)].parameters) ps.kept(id, *p);
  };
  ps.group(1, f.groups[0].name, f.groups[0].description);
  ps.int16s(1, "USED", {std::uint16_t(f.points)}, true);
  ps.float1(1, "SCALE", f.scale);
  ps.float1(1, "RATE", f.rate);
  ps.int16s(1, "DATA_START", {data_start}, true);
  ps.int16s(1, "FRAMES", {frames16}, true);
  ps.text(1, "UNITS", f.units);
  texts_continued(ps, 1, "LABELS", t.labels);
  for (const auto& m : f.model_lists) {
    ps.texts(1, std::string(m.list->list), m.labels, width_of(m.labels));
    ps.text(1, std::string(m.list->units_parameter), m.unit);
  }
  // The kept POINT parameters, but for the model-output units just written from the trajectory
  // (those of kinds it lacks stay the section's).
  for (const auto* p : f.groups[0].parameters) {
    const bool written = std::any_of(f.model_lists.begin(), f.model_lists.end(), [&](const auto& m) {
      return detail::iequals(p->name, m.list->units_parameter);
    });
    if (!written) ps.kept(1, *p);
  }

  const analog_set& a = t.analog;
  ps.group(2, f.groups[1].name, f.groups[1].description);
  ps.int16s(2, "USED", {std::uint16_t(f.analog_channels)}, true);
  ps.float1(2, "RATE", f.analog_channels > 0 ? float(a.rate_hz) : f.rate);
  ps.float1(2, "GEN_SCALE", f.analog_channels > 0 ? float(a.general_scale) : 1.0F);
  if (f.analog_channels > 0) {
    texts_continued(ps, 2, "LABELS", a.labels);
    texts_continued(ps, 2, "DESCRIPTIONS",
                    a.descriptions.empty() ? std::vector<std::string>(f.analog_channels) : a.descriptions);
    texts_continued(ps, 2, "UNITS", a.units.empty() ? std::vector<std::string>(f.analog_channels) : a.units);
    floats_continued(ps, 2, "SCALE", a.scale);
    offsets_continued(ps, 2, a.offset, f.analog_unsigned);
    ps.text(2, "FORMAT", f.analog_unsigned ? "UNSIGNED" : "SIGNED");
  }
  kept(2);

  ps.group(3, f.groups[2].name, f.groups[2].description);
  ps.int16s(3, "ACTUAL_START_FIELD", {std::uint16_t(f.first & 0xFFFF), std::uint16_t(f.first >> 16)});
  ps.int16s(3, "ACTUAL_END_FIELD", {std::uint16_t(f.last & 0xFFFF), std::uint16_t(f.last >> 16)});
  if (f.groups[2].find("CAMERA_RATE") == nullptr) ps.float1(3, "CAMERA_RATE", f.rate);
  kept(3);

  for (std::size_t g = 3; g < f.groups.size(); ++g) {
    const auto id = std::int8_t(g + 1);
    ps.group(id, f.groups[g].name, f.groups[g].description);
    kept(id);
  }
  if (!f.kept_manufacturer) {
    const auto id = std::int8_t(f.groups.size() + 1);
    ps.group(id, "MANUFACTURER", "Software that wrote this file");
    ps.text(id, "COMPANY", "knotstream");
    ps.text(id, "SOFTWARE", "knotstream formats");
  }
  if (ps.overlong()) {
    return make_error("a parameter record is longer than the 32767 bytes its link can span");
  }
  return ps.finish();
}

// The parameter section padded to whole blocks, with its block count in byte 2. Its length
// decides DATA_START, which the section holds: built once to measure, then for real.
result<std::vector<std::uint8_t>> parameter_blocks(const trajectory& t, const file_fields& f,
                                                   std::uint16_t& data_start) {
  auto measure = parameter_chain(t, f, 0);
  if (!measure) return measure.err();
  const std::size_t section_blocks = (measure->size() + k_block - 1) / k_block;
  if (section_blocks > 255) {
    return make_error("parameter section would need " + std::to_string(section_blocks) +
                      " blocks; C3D allows 255");
  }
  data_start = std::uint16_t(2 + section_blocks);
  auto params = parameter_chain(t, f, data_start);
  if (!params) return params.err();
  (*params)[2] = std::uint8_t(section_blocks);
  params->resize(section_blocks * k_block, 0);
  return params;
}

// The 512-byte header block (parameter section at block 2).
void write_header(std::vector<std::uint8_t>& out, const file_fields& f, std::uint16_t data_start) {
  out[0] = 2;
  out[1] = 0x50;
  put_u16(out, 2, std::uint16_t(f.points));
  put_u16(out, 4, std::uint16_t(f.analog_words));
  put_u16(out, 6, std::uint16_t(std::min<std::uint64_t>(f.first, 65535)));
  put_u16(out, 8, std::uint16_t(std::min<std::uint64_t>(f.last, 65535)));
  put_u16(out, 10, 0);
  put_f32(out, 12, f.scale);
  put_u16(out, 16, data_start);
  put_u16(out, 18, std::uint16_t(f.analog_channels == 0 ? 0 : f.analog_words / f.analog_channels));
  put_f32(out, 20, f.rate);
  put_u16(out, 298, 12345);  // c3d.org: the key that says event labels are 4 characters
}

// Point data, frame by frame: x, y, z and the residual word (-1: invalid, written as zeros),
// then the frame's analog numbers as stored.
result<void> append_samples(std::vector<std::uint8_t>& out, const trajectory& t,
                            const file_fields& f) {
  const analog_set& a = t.analog;
  for (std::size_t fr = 0; fr < f.frames; ++fr) {
    for (std::size_t m = 0; m < f.points; ++m) {
      const std::size_t i = fr * f.points + m;
      const vec3 p = t.positions_mm[i];
      const double k = f.from_unit[m];
      const bool valid = t.valid[i] != 0 && p.finite();
      const double x = valid ? p.x / k : 0, y = valid ? p.y / k : 0, z = valid ? p.z / k : 0;
      if (f.is_float) {
        // A valid sample at exactly the origin would read back as missing (x = y = z = 0 is a gap
        // in C3D): its z is written as the smallest normal float instead (1.2e-38, also a VAX F
        // number), a change no unit can see.
        const bool origin = valid && float(x) == 0 && float(y) == 0 && float(z) == 0;
        append_f32(out, float(x));
        append_f32(out, float(y));
        append_f32(out, origin ? std::numeric_limits<float>::min() : float(z));
        append_f32(out, valid ? 0.0F : -1.0F);
      } else {
        for (double v : {x, y, z}) {
          const double q = std::nearbyint(v / double(f.scale));
          if (!(std::abs(q) <= 32767)) {
            return make_error("value " + std::to_string(v) + " " + t.unit(m) + " at frame index " +
                              std::to_string(fr) + ", channel " + t.labels[m] +
                              " does not fit int16 with scale " + std::to_string(f.scale));
          }
          append_u16(out, std::uint16_t(static_cast<std::int16_t>(q)));
        }
        append_u16(out, valid ? 0 : 0xFFFF);
      }
    }
    const float* s = a.stored.data() + fr * f.analog_words;
    for (std::size_t k = 0; k < f.analog_words; ++k) {
      if (f.is_float) {
        append_f32(out, s[k]);
        continue;
      }
      const double lo = f.analog_unsigned ? 0 : -32768, hi = f.analog_unsigned ? 65535 : 32767;
      if (!(s[k] == std::nearbyint(s[k]) && s[k] >= lo && s[k] <= hi)) {
        return make_error("analog number " + std::to_string(s[k]) + " of channel " +
                          a.labels[k % f.analog_channels] + " at frame index " +
                          std::to_string(fr) + " is not a " +
                          (f.analog_unsigned ? "unsigned" : "signed") +
                          " 16-bit integer; int16 storage cannot hold it (use float storage)");
      }
      append_u16(out, std::uint16_t(std::int32_t(s[k]) & 0xFFFF));
    }
  }
  return {};
}

// The kept section's groups (none when the trajectory has none or it is not a C3D section).
std::vector<c3d_group> parse_kept(const source_parameters& p) {
  if (p.empty() || p.format != 1 || p.bytes.size() < 4) return {};
  const auto proc = p.processor >= 84 && p.processor <= 86 ? static_cast<c3d_processor>(p.processor)
                                                           : c3d_processor::intel;
  std::vector<std::string> warnings;  // the reader said them when it read the section
  return detail::parse_c3d_parameters(p.bytes, proc, 4, p.bytes.size(), warnings);
}

}  // namespace

result<std::vector<std::uint8_t>> write_c3d(const trajectory& t, const c3d_write_options& options) {
  auto width = check_writable(t);
  if (!width) return width.err();
  if (auto r = check_analog(t.analog, t.frames); !r) return r.err();
  auto lists = model_plan(t);
  if (!lists) return lists.err();
  file_fields f;
  f.points = t.marker_count();
  f.frames = t.frames;
  f.label_width = *width;
  f.model_lists = std::move(*lists);

  // Marker values go in the trajectory's own units when they are a known length unit, so that a
  // file read from metres is written back in metres with the same float32 values. Model outputs
  // are written in their own unit.
  const auto unit_mm = detail::mm_per_unit(t.original_units);
  const double from_mm = unit_mm ? *unit_mm : 1.0;
  f.units = std::string(detail::trim(t.original_units));
  if (f.units.empty()) f.units = "mm";
  f.from_unit.assign(f.points, from_mm);
  for (std::size_t c = 0; c < f.points; ++c) {
    if (is_model_output(t.kind(c))) f.from_unit[c] = 1;
  }

  auto scale = choose_scale(t, options, f.from_unit);
  if (!scale) return scale.err();
  f.is_float = options.storage == c3d_storage::float32;
  f.scale = *scale;
  f.rate = float(t.rate_hz);
  f.first = f.frames == 0 ? 1 : std::uint64_t(t.first_frame);
  f.last = f.frames == 0 ? 0 : f.first + f.frames - 1;

  const analog_set& a = t.analog;
  f.analog_channels = a.channel_count();
  f.analog_words = f.analog_channels * (f.analog_channels == 0 ? 0 : a.samples_per_frame);
  f.analog_unsigned =
      std::any_of(a.offset.begin(), a.offset.end(), [](double o) { return o > 32767; }) ||
      std::any_of(a.stored.begin(), a.stored.end(), [](float s) { return s > 32767; });

  const auto source = parse_kept(t.parameters);
  f.groups = kept_groups(source, t);
  f.kept_manufacturer = std::any_of(f.groups.begin(), f.groups.end(), [](const kept_group& g) {
    return detail::iequals(g.name, "MANUFACTURER");
  });
  if (f.groups.size() + (f.kept_manufacturer ? 0 : 1) > 127) {
    return make_error("C3D holds at most 127 parameter groups, not " +
                      std::to_string(f.groups.size() + 1));
  }

  std::uint16_t data_start = 0;
  auto params = parameter_blocks(t, f, data_start);
  if (!params) return params.err();

  const std::size_t word = f.is_float ? 4 : 2;
  const std::size_t data_bytes = f.frames * (f.points * 4 + f.analog_words) * word;
  std::vector<std::uint8_t> out(k_block, 0);
  out.reserve(k_block + params->size() + data_bytes + k_block);
  write_header(out, f, data_start);
  out.insert(out.end(), params->begin(), params->end());
  if (auto r = append_samples(out, t, f); !r) return r.err();
  out.resize((out.size() + k_block - 1) / k_block * k_block, 0);
  return out;
}

}  // namespace knotstream::formats
