// C3D reader. Hand-written rather than wrapping a library because it must read the files other
// readers refuse (MIPS, a BKIN file whose 163-byte description trips a signed length byte) and the
// inconsistent ones (Optotrak's header that declares 1149 frames over 29), and because it must
// treat every byte as hostile: each length and offset is checked against the input before use,
// and nothing is allocated that the input size cannot justify.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "knotstream/formats/c3d.hpp"
#include "c3d_parameters.hpp"
#include "units.hpp"

namespace knotstream::formats {
namespace {

constexpr std::size_t k_block = 512;

std::string num(std::uint64_t v) { return std::to_string(v); }

// How multi-byte values are encoded for one processor type.
struct decoder {
  c3d_processor proc = c3d_processor::intel;

  [[nodiscard]] std::uint16_t u16(const std::uint8_t* p) const {
    if (proc == c3d_processor::mips) return std::uint16_t((p[0] << 8) | p[1]);
    return std::uint16_t(p[0] | (p[1] << 8));
  }
  [[nodiscard]] std::int16_t i16(const std::uint8_t* p) const {
    return static_cast<std::int16_t>(u16(p));
  }
  [[nodiscard]] float f32(const std::uint8_t* p) const { return decode_f32(proc, p); }

  static float decode_f32(c3d_processor proc, const std::uint8_t* p) {
    if (proc == c3d_processor::intel) {
      return std::bit_cast<float>(std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) |
                                  (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[3]) << 24));
    }
    if (proc == c3d_processor::mips) {
      return std::bit_cast<float>((std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) |
                                  (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]));
    }
    // VAX F_floating: the 16-bit words are swapped relative to IEEE little-endian, and the
    // exponent is biased by 129 rather than 127 (a factor of 4).
    const std::uint32_t bits = std::uint32_t(p[2]) | (std::uint32_t(p[3]) << 8) |
                               (std::uint32_t(p[0]) << 16) | (std::uint32_t(p[1]) << 24);
    const std::uint32_t exponent = (bits >> 23) & 0xFF;
    if (exponent == 0) {
      // VAX zero (sign clear) or reserved operand (sign set): there is no VAX denormal.
      return (bits & 0x80000000U) ? std::numeric_limits<float>::quiet_NaN() : 0.0F;
    }
    // Exponent field 255 is an ordinary VAX number; subtracting 2 from the field is an exact
    // divide by 4 for every exponent >= 3, and the IEEE division rounds the tiny rest.
    if (exponent >= 3) return std::bit_cast<float>(bits - (2U << 23));
    return std::bit_cast<float>(bits) / 4.0F;
  }
};

// ---- parameter section -----------------------------------------------------------------------

std::size_t element_size(std::int8_t type) {
  switch (type) {
    case -1: return 1;
    case 1: return 1;
    case 2: return 2;
    case 4: return 4;
    default: return 0;
  }
}

struct pending_parameter {
  std::int8_t group_id;
  c3d_parameter parameter;
};

// One group or parameter record at `pos` (its name length and group id are non-zero), appended
// to `groups` or `params`. Returns where the next record starts, or 0 when this one ends the
// chain (link 0). Errors say what in the record does not fit, at which byte.
result<std::size_t> parse_record(std::span<const std::uint8_t> in, const decoder& dec,
                                 std::size_t pos, std::size_t limit, std::vector<c3d_group>& groups,
                                 std::vector<pending_parameter>& params) {
  auto need = [&](std::size_t at, std::size_t n, const char* what) -> result<void> {
    if (at > limit || n > limit - at) {
      // The offset is where `what` starts; the text says by how much it overruns rather than
      // the section's end, which is that same byte when the file is cut there.
      return make_error(std::string(what) + " runs past the end of the parameter section by " +
                            num(at + n - limit) + " bytes",
                        at);
    }
    return {};
  };
  const std::uint8_t* rec = in.data() + pos;
  const int name_len = std::abs(int(static_cast<std::int8_t>(rec[0])));  // < 0: locked
  const auto id = static_cast<std::int8_t>(rec[1]);
  if (auto r = need(pos + 2, std::size_t(name_len) + 2, "the name"); !r) return r.err();
  std::string name(reinterpret_cast<const char*>(rec + 2), std::size_t(name_len));
  const std::size_t link_at = pos + 2 + std::size_t(name_len);
  const std::int16_t link = dec.i16(in.data() + link_at);
  std::size_t body = link_at + 2;
  if (id < 0) {
    if (auto r = need(body, 1, "the description length"); !r) return r.err();
    const std::size_t desc_len = in[body];  // unsigned: 163-byte descriptions exist (BKIN)
    if (auto r = need(body + 1, desc_len, "the group description"); !r) return r.err();
    c3d_group g;
    g.name = std::string(detail::trim(name));
    g.description.assign(reinterpret_cast<const char*>(in.data() + body + 1), desc_len);
    g.id = static_cast<std::int8_t>(-id);
    groups.push_back(std::move(g));
  } else {
    if (auto r = need(body, 2, "the type and dimension count"); !r) return r.err();
    const auto type = static_cast<std::int8_t>(in[body]);
    const std::size_t ndims = in[body + 1];
    const std::size_t esize = element_size(type);
    if (esize == 0) {
      return make_error("parameter " + name + " has unknown element type " + num(std::uint64_t(
                            std::uint8_t(type))) + " (expected -1, 1, 2 or 4)",
                        body);
    }
    if (auto r = need(body + 2, ndims, "the dimensions"); !r) return r.err();
    c3d_parameter p;
    p.name = std::string(detail::trim(name));
    p.type = static_cast<c3d_parameter_type>(type);
    p.offset = pos;
    p.dims.assign(in.data() + body + 2, in.data() + body + 2 + ndims);
    // Up to 255 dimensions of up to 255: check against the bytes left as we multiply, so the
    // product never overflows (count <= room before each multiply by at most 255).
    const std::size_t data_at = body + 2 + ndims;
    const std::uint64_t room = data_at <= limit ? (limit - data_at) / esize : 0;
    const bool empty = std::find(p.dims.begin(), p.dims.end(), 0) != p.dims.end();
    std::uint64_t count = empty ? 0 : 1;
    // A scalar (no dimensions) still needs room for its one element.
    for (std::size_t k = 0; k <= p.dims.size() && !empty; ++k) {
      if (k < p.dims.size()) count *= p.dims[k];
      if (count > room) {
        return make_error("parameter " + name + " declares more data than the parameter " +
                              "section holds (it ends at byte " + num(limit) + ")",
                          body + 2);
      }
    }
    const std::uint8_t* data = in.data() + data_at;
    if (type == -1) {
      const std::size_t len = p.dims.empty() ? 1 : p.dims[0];
      const std::size_t n = len == 0 ? 0 : count / len;
      p.characters.assign(reinterpret_cast<const char*>(data), std::size_t(count));
      p.strings.reserve(n);
      for (std::size_t i = 0; i < n; ++i) {
        p.strings.emplace_back(
            detail::trim({reinterpret_cast<const char*>(data + i * len), len}));
      }
    } else {
      p.numbers.resize(count);
      for (std::size_t i = 0; i < count; ++i) {
        const std::uint8_t* e = data + i * esize;
        p.numbers[i] = type == 1 ? double(e[0]) : type == 2 ? double(dec.i16(e)) : double(dec.f32(e));
      }
    }
    const std::size_t desc_at = data_at + count * esize;
    if (auto r = need(desc_at, 1, "the description length"); !r) return r.err();
    const std::size_t desc_len = in[desc_at];
    if (auto r = need(desc_at + 1, desc_len, "the parameter description"); !r) return r.err();
    p.description.assign(reinterpret_cast<const char*>(in.data() + desc_at + 1), desc_len);
    params.push_back({id, std::move(p)});
  }
  if (link == 0) return std::size_t(0);
  if (link < 0) {
    return make_error("parameter " + name + " links backwards (offset " +
                          std::to_string(int(link)) + "): the parameter chain would not end",
                      link_at);
  }
  return link_at + std::size_t(link);
}

// Walk the group/parameter chain from `start` up to `limit` (exclusive). Records are linked by a
// signed 16-bit forward offset; a zero offset or a zero name length ends the chain. Every link
// must move forward, so the walk ends after at most (limit - start) steps. A record that does
// not fit (it runs past `limit`, declares more data than there is, has an unknown type or links
// backwards) ends the chain with a warning: the records before it are kept, as tolerant readers
// do (c3d.org sample18 runs its last group into the data section).
std::vector<c3d_group> parse_parameters(std::span<const std::uint8_t> in, const decoder& dec,
                                        std::size_t start, std::size_t limit,
                                        std::vector<std::string>& warnings) {
  std::vector<c3d_group> groups;
  std::vector<pending_parameter> params;
  std::size_t pos = start;
  while (pos + 2 <= limit) {
    if (in[pos] == 0) break;  // name length 0: the end marker
    if (in[pos + 1] == 0) {
      warnings.push_back("parameter record at byte " + num(pos) +
                         " has group id 0; parameter section ends there");
      break;
    }
    auto next = parse_record(in, dec, pos, limit, groups, params);
    if (!next) {
      warnings.push_back("parameter record at byte " + num(pos) + ": " + next.err().describe() +
                         "; the parameter section is read up to that record, the rest ignored");
      break;
    }
    if (*next == 0) break;
    pos = *next;
  }
  for (auto& p : params) {
    auto it = std::find_if(groups.begin(), groups.end(),
                           [&](const c3d_group& g) { return g.id == p.group_id; });
    if (it == groups.end()) {
      warnings.push_back("parameter " + p.parameter.name + " at byte " + num(p.parameter.offset) +
                         " belongs to undefined group " + std::to_string(int(p.group_id)) +
                         "; ignored");
      continue;
    }
    it->parameters.push_back(std::move(p.parameter));
  }
  return groups;
}

// A count stored as int16 is unsigned in practice (frame counts above 32767).
std::optional<std::uint64_t> count_value(const c3d_parameter* p, std::size_t index = 0) {
  if (p == nullptr || p->numbers.size() <= index) return std::nullopt;
  double v = p->numbers[index];
  if (p->type == c3d_parameter_type::int16 && v < 0) v += 65536.0;
  if (!std::isfinite(v) || v < 0 || v > 4.0e9) return std::nullopt;
  return std::uint64_t(v);
}

std::optional<double> real_value(const c3d_parameter* p) {
  if (p == nullptr || p->numbers.empty()) return std::nullopt;
  return p->numbers[0];
}

// TRIAL:ACTUAL_START_FIELD / END_FIELD: two unsigned 16-bit words, low word first.
std::optional<std::uint64_t> field_value(const c3d_parameter* p) {
  if (p == nullptr || p->numbers.empty()) return std::nullopt;
  const auto lo = count_value(p, 0);
  const auto hi = p->numbers.size() > 1 ? count_value(p, 1) : std::optional<std::uint64_t>(0);
  if (!lo || !hi) return std::nullopt;
  if (p->type == c3d_parameter_type::int16) return *lo + (*hi << 16);
  return *lo;  // a float or byte field is the value itself
}

}  // namespace

std::vector<c3d_group> detail::parse_c3d_parameters(std::span<const std::uint8_t> in,
                                                    c3d_processor processor, std::size_t start,
                                                    std::size_t limit,
                                                    std::vector<std::string>& warnings) {
  return parse_parameters(in, decoder{processor}, start, std::min(limit, in.size()), warnings);
}

namespace {

// ---- point data ------------------------------------------------------------------------------

template <c3d_processor P, bool Float>
void decode_points(const std::uint8_t* data, std::size_t frames, std::size_t points,
                   std::size_t frame_bytes, double scale, const double* to_unit, trajectory& t,
                   c3d_missing_counts& missing) {
  constexpr std::size_t w = Float ? 4 : 2;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const decoder dec{P};
  for (std::size_t f = 0; f < frames; ++f) {
    const std::uint8_t* p = data + f * frame_bytes;
    vec3* out = t.positions_mm.data() + f * points;
    std::uint8_t* ok = t.valid.data() + f * points;
    for (std::size_t m = 0; m < points; ++m, p += 4 * w) {
      double x, y, z;
      bool residual_negative;
      if constexpr (Float) {
        x = decoder::decode_f32(P, p);
        y = decoder::decode_f32(P, p + 4);
        z = decoder::decode_f32(P, p + 8);
        residual_negative = decoder::decode_f32(P, p + 12) < 0.0F;
      } else {
        x = double(dec.i16(p)) * scale;
        y = double(dec.i16(p + 2)) * scale;
        z = double(dec.i16(p + 4)) * scale;
        residual_negative = dec.i16(p + 6) < 0;
      }
      bool valid = false;
      if (residual_negative) {
        ++missing.residual_negative;
      } else if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        ++missing.nan_coordinate;
      } else if (x == 0 && y == 0 && z == 0) {
        ++missing.all_zero;
      } else {
        valid = true;
      }
      if (valid) {
        out[m] = vec3{x * to_unit[m], y * to_unit[m], z * to_unit[m]};
        ok[m] = 1;
      } else {
        out[m] = vec3{nan, nan, nan};
        ok[m] = 0;
      }
    }
  }
}

template <c3d_processor P>
void decode_points(bool is_float, const std::uint8_t* data, std::size_t frames, std::size_t points,
                   std::size_t frame_bytes, double scale, const double* to_unit, trajectory& t,
                   c3d_missing_counts& missing) {
  if (is_float) {
    decode_points<P, true>(data, frames, points, frame_bytes, scale, to_unit, t, missing);
  } else {
    decode_points<P, false>(data, frames, points, frame_bytes, scale, to_unit, t, missing);
  }
}

// ---- read_c3d's steps, in file order -----------------------------------------------------------

// What the header says that the parameters may override.
struct header_fields {
  std::size_t param_at = 0;  // byte offset of the parameter section
  std::size_t points = 0;    // word 2
  float scale = 0;           // words 7-8
  float rate = 0;            // words 11-12
};

// The 512-byte header and the parameter section's 4-byte prefix (which gives the processor type).
result<header_fields> read_header(std::span<const std::uint8_t> in, c3d_info& info,
                                  std::vector<std::string>& warn) {
  if (in.empty()) return make_error("empty input: a C3D file holds at least a 512-byte header", 0);
  if (in.size() < k_block) {
    return make_error("truncated C3D header: " + num(in.size()) + " bytes, need 512", in.size());
  }
  if (in[1] != 0x50) {
    return make_error("not a C3D file: header byte 1 is " + num(in[1]) + ", expected 80 (0x50)", 1);
  }
  info.parameter_block = in[0];
  if (info.parameter_block == 0) {
    return make_error("header byte 0 gives parameter block 0; blocks are numbered from 1", 0);
  }
  header_fields hf;
  hf.param_at = (std::size_t(info.parameter_block) - 1) * k_block;
  if (hf.param_at + 4 > in.size()) {
    return make_error("parameter section at block " + num(info.parameter_block) + " (byte " +
                          num(hf.param_at) + ") lies past the end of the file (" + num(in.size()) +
                          " bytes)",
                      0);
  }
  const std::uint8_t proc_byte = in[hf.param_at + 3];
  if (proc_byte == 0) {
    // Left unset by a writer (c3dio's examples/simple.c3d): Intel is what such writers run on
    // and the default of the standard's own software; the byte says nothing else.
    warn.push_back("processor type byte is 0 (unset); reading the file as Intel (84)");
    info.processor = c3d_processor::intel;
  } else if (proc_byte < 84 || proc_byte > 86) {
    return make_error("unknown processor type " + num(proc_byte) +
                          " (expected 84 Intel, 85 DEC or 86 MIPS)",
                      hf.param_at + 3);
  } else {
    info.processor = static_cast<c3d_processor>(proc_byte);
  }
  info.parameter_blocks = in[hf.param_at + 2];
  const decoder dec{info.processor};

  const std::uint8_t* h = in.data();
  hf.points = dec.u16(h + 2);
  info.analog_words_per_frame = dec.u16(h + 4);
  info.header_first_frame = dec.u16(h + 6);
  info.header_last_frame = dec.u16(h + 8);
  hf.scale = dec.f32(h + 12);
  info.header_data_start = dec.u16(h + 16);
  hf.rate = dec.f32(h + 20);
  return hf;
}

// The group/parameter chain into info.groups. Without a POINT group (an empty parameter section:
// c3d.org sample20) the header alone describes the points, with a warning.
void read_parameter_section(std::span<const std::uint8_t> in, const header_fields& hf,
                            c3d_info& info, std::vector<std::string>& warn) {
  // The chain ends where the data starts. The section's declared block count is not a bound:
  // Dance1 declares 3 blocks and uses 10, walkingOptiTrack declares 8 and uses 2.
  std::size_t limit = in.size();
  if (info.header_data_start > info.parameter_block &&
      (std::size_t(info.header_data_start) - 1) * k_block <= in.size()) {
    limit = (std::size_t(info.header_data_start) - 1) * k_block;
  }
  info.groups = parse_parameters(in, decoder{info.processor}, hf.param_at + 4, limit, warn);
  if (info.group("POINT") == nullptr) {
    std::string rate;
    detail::append_number(rate, double(hf.rate));
    warn.push_back("no POINT group in the parameter section (at byte " + num(hf.param_at) +
                   "): the header alone describes the points (" + num(hf.points) +
                   " points, frames " + num(info.header_first_frame) + " to " +
                   num(info.header_last_frame) + ", " + rate + " Hz); labels are generated");
  }
}

// Point count, scale and storage, frame rate and the analog figures: the parameters, reconciled
// with the header.
result<void> reconcile_point_parameters(const header_fields& hf, c3d_info& info, trajectory& t) {
  std::vector<std::string>& warn = t.warnings;
  // POINT:USED, unless it disagrees with the header: choose_point_count settles that.
  info.point_count = count_value(info.parameter("POINT", "USED")).value_or(hf.points);
  const auto scale_param = real_value(info.parameter("POINT", "SCALE"));
  info.point_scale = scale_param.value_or(hf.scale);
  if (!std::isfinite(info.point_scale)) {
    return make_error("POINT:SCALE is not a finite number", scale_param ? 
                      info.parameter("POINT", "SCALE")->offset : 12);
  }
  info.storage = info.point_scale < 0 ? c3d_storage::float32 : c3d_storage::int16;
  if (info.storage == c3d_storage::int16 && info.point_scale == 0 && info.point_count > 0) {
    warn.push_back("POINT:SCALE is 0: every int16 sample decodes to 0 and is missing");
  }
  const auto rate_param = real_value(info.parameter("POINT", "RATE"));
  if (rate_param && std::isfinite(*rate_param) && *rate_param > 0) {
    t.rate_hz = *rate_param;
  } else if (std::isfinite(hf.rate) && hf.rate > 0) {
    t.rate_hz = hf.rate;
  } else {
    t.rate_hz = 0;
    warn.push_back("no usable frame rate (POINT:RATE and header words 11-12); rate unknown");
  }
  info.analog_channels = count_value(info.parameter("ANALOG", "USED")).value_or(0);
  info.analog_rate_hz = real_value(info.parameter("ANALOG", "RATE")).value_or(0);
  return {};
}

// Frame count and first frame number: the header (last - first + 1) unless it cannot represent
// the recording, in which case TRIAL:ACTUAL_START_FIELD/END_FIELD (32-bit) describe it.
result<void> resolve_frame_range(c3d_info& info, trajectory& t) {
  std::vector<std::string>& warn = t.warnings;
  info.parameter_frames = count_value(info.parameter("POINT", "FRAMES"));
  info.trial_start_field = field_value(info.parameter("TRIAL", "ACTUAL_START_FIELD"));
  info.trial_end_field = field_value(info.parameter("TRIAL", "ACTUAL_END_FIELD"));
  const bool header_ok = info.header_last_frame >= info.header_first_frame;
  const bool trial_ok = info.trial_start_field && info.trial_end_field &&
                        *info.trial_end_field >= *info.trial_start_field;
  std::int64_t first_frame = info.header_first_frame;
  if (trial_ok && (*info.trial_end_field > 65535 || !header_ok)) {
    first_frame = std::int64_t(*info.trial_start_field);
    info.declared_frames = *info.trial_end_field - *info.trial_start_field + 1;
  } else if (header_ok) {
    info.declared_frames = std::uint64_t(info.header_last_frame) - info.header_first_frame + 1;
    if (trial_ok && (*info.trial_start_field != info.header_first_frame ||
                     *info.trial_end_field != info.header_last_frame)) {
      warn.push_back("TRIAL:ACTUAL_START_FIELD/END_FIELD (" + num(*info.trial_start_field) +
                     ".." + num(*info.trial_end_field) + ") disagree with the header (" +
                     num(info.header_first_frame) + ".." + num(info.header_last_frame) +
                     "); using the header");
    }
  } else if (info.parameter_frames) {
    info.declared_frames = *info.parameter_frames;
    warn.push_back("header last frame " + num(info.header_last_frame) + " is before first frame " +
                   num(info.header_first_frame) + "; using POINT:FRAMES");
  } else {
    return make_error("header last frame " + num(info.header_last_frame) +
                          " is before first frame " + num(info.header_first_frame) +
                          " and no POINT:FRAMES or TRIAL fields give the count",
                      8);
  }
  if (info.parameter_frames && *info.parameter_frames != info.declared_frames) {
    warn.push_back("POINT:FRAMES is " + num(*info.parameter_frames) + " but the header declares " +
                   num(info.declared_frames) + " frames (first " + std::to_string(first_frame) +
                   "); using the header");
  }
  if (first_frame == 0) {
    warn.push_back("first frame number is 0 (C3D numbers frames from 1); kept as 0");
  }
  t.first_frame = first_frame;
  return {};
}

// Data start: the header word unless it is unusable, then POINT:DATA_START. Returns its byte
// offset.
result<std::size_t> resolve_data_start(std::span<const std::uint8_t> in, c3d_info& info,
                                       std::vector<std::string>& warn) {
  if (const auto* ds = info.parameter("POINT", "DATA_START")) {
    if (auto v = count_value(ds)) info.parameter_data_start = std::uint32_t(*v);
  }
  auto usable_start = [&](std::uint64_t block) {
    return block > info.parameter_block && (block - 1) * k_block <= in.size();
  };
  if (info.point_count == 0 && info.analog_words_per_frame == 0) {
    // No point and no analog values per frame: there is no data section to find (c3dio's
    // examples/simple.c3d has data start 0). Frames of nothing need no bytes.
    info.data_start_block = usable_start(info.header_data_start) ? info.header_data_start : 0;
    return in.size();
  }
  if (usable_start(info.header_data_start)) {
    info.data_start_block = info.header_data_start;
    if (info.parameter_data_start && *info.parameter_data_start != info.header_data_start) {
      warn.push_back("POINT:DATA_START is " + num(*info.parameter_data_start) +
                     " but header word 9 says " + num(info.header_data_start) +
                     "; using the header");
    }
  } else if (info.parameter_data_start && usable_start(*info.parameter_data_start)) {
    info.data_start_block = *info.parameter_data_start;
    warn.push_back("header word 9 (data start block " + num(info.header_data_start) +
                   ") is unusable; using POINT:DATA_START " + num(*info.parameter_data_start));
  } else {
    return make_error("data start block " + num(info.header_data_start) +
                          " (header word 9) is not after the parameter section (block " +
                          num(info.parameter_block) + ") or lies past the end of the file (" +
                          num(in.size()) + " bytes), and POINT:DATA_START does not help",
                      16);
  }
  return (std::size_t(info.data_start_block) - 1) * k_block;
}

// POINT:USED against header word 2, once the data section is known: POINT:USED, unless the
// declared frames fit in the data with the header's count and not with POINT:USED's
// (kyowadengyo.c3d, c3d.org sample27: POINT:USED 12, header 11, 11 labels, and 12 points would
// turn its smooth int16 tracks into noise).
void choose_point_count(std::span<const std::uint8_t> in, std::size_t data_at, std::size_t header_points,
                        c3d_info& info, std::vector<std::string>& warn) {
  const std::size_t used = info.point_count;
  if (used == header_points) return;
  const std::uint64_t word_bytes = info.storage == c3d_storage::float32 ? 4 : 2;
  const std::uint64_t available = in.size() - data_at;
  auto fits = [&](std::uint64_t points) {
    const std::uint64_t frame_bytes = (4 * points + info.analog_words_per_frame) * word_bytes;
    return frame_bytes == 0 || info.declared_frames <= available / frame_bytes;
  };
  if (!fits(used) && fits(header_points)) {
    info.point_count = header_points;
    warn.push_back("POINT:USED is " + num(used) + " but header word 2 says " + num(header_points) +
                   "; using the header: only with " + num(header_points) + " points do the " +
                   num(info.declared_frames) + " declared frames fit in the data section");
  } else {
    warn.push_back("POINT:USED is " + num(used) + " but header word 2 says " +
                   num(header_points) + "; using POINT:USED");
  }
}

// Frames to read: never trust a count the data section cannot hold.
result<std::uint64_t> frames_to_read(std::span<const std::uint8_t> in, std::size_t data_at,
                                     c3d_info& info, std::vector<std::string>& warn) {
  const std::uint64_t word_bytes = info.storage == c3d_storage::float32 ? 4 : 2;
  const std::uint64_t frame_words = 4 * std::uint64_t(info.point_count) + info.analog_words_per_frame;
  info.frame_bytes = std::size_t(frame_words * word_bytes);
  const std::size_t available = in.size() - data_at;
  info.frames_in_file = info.frame_bytes == 0 ? info.declared_frames : available / info.frame_bytes;
  std::uint64_t frames = info.declared_frames;
  if (frames > info.frames_in_file) {
    if (info.frames_in_file == 0) {
      return make_error("data section at byte " + num(data_at) + " holds no complete frame: " +
                            num(info.declared_frames) + " frames declared, a frame is " +
                            num(info.frame_bytes) + " bytes (" + num(info.point_count) +
                            " points, " + num(info.analog_words_per_frame) +
                            " analog values), " + num(available) + " bytes left",
                        data_at);
    }
    warn.push_back("the header declares " + num(info.declared_frames) +
                   " frames but the file holds only " + num(info.frames_in_file) +
                   " complete frames; reading " + num(info.frames_in_file));
    frames = info.frames_in_file;
  }
  return frames;
}

// GROUP:NAME, NAME2, NAME3, ... (how C3D continues a list past 255 entries), in order. An
// empty NAMEn ends the list too: otherwise a hostile file of empty NAMEn makes the callers'
// loops quadratic in the parameter count.
std::vector<const c3d_parameter*> continued(const c3d_info& info, std::string_view group,
                                            std::string_view name) {
  std::vector<const c3d_parameter*> out;
  for (int i = 1;; ++i) {
    const std::string n = i == 1 ? std::string(name) : std::string(name) + std::to_string(i);
    const auto* p = info.parameter(group, n);
    if (p == nullptr || (p->strings.empty() && p->numbers.empty())) break;
    out.push_back(p);
  }
  return out;
}

// The first `count` strings of a continued list (fewer when the file has fewer).
std::vector<std::string> continued_strings(const c3d_info& info, std::string_view group,
                                           std::string_view name, std::size_t count) {
  std::vector<std::string> out;
  out.reserve(count);
  for (const auto* p : continued(info, group, name)) {
    for (const auto& s : p->strings) {
      if (out.size() == count) return out;
      out.push_back(s);
    }
  }
  return out;
}

// The first `count` numbers of a continued list (fewer when the file has fewer).
std::vector<double> continued_numbers(const c3d_info& info, std::string_view group,
                                      std::string_view name, std::size_t count) {
  std::vector<double> out;
  out.reserve(count);
  for (const auto* p : continued(info, group, name)) {
    for (double v : p->numbers) {
      if (out.size() == count) return out;
      out.push_back(v);
    }
  }
  return out;
}

// POINT:LABELS, LABELS2, ...; points without one are named point_<n>.
void read_labels(const c3d_info& info, trajectory& t) {
  const std::size_t points = info.point_count;
  t.labels = continued_strings(info, "POINT", "LABELS", points);
  std::size_t unnamed = 0;
  for (std::size_t i = 0; i < points; ++i) {
    if (i >= t.labels.size()) t.labels.emplace_back();
    if (t.labels[i].empty()) {
      t.labels[i] = "point_" + std::to_string(i + 1);
      ++unnamed;
    }
  }
  if (unnamed > 0) {
    t.warnings.push_back(num(unnamed) + " of " + num(points) +
                         " points have no label in POINT:LABELS...; named point_<n>");
  }
}

// The model outputs: the points POINT:ANGLES/FORCES/... list (info.model_output), with their
// kinds and units (POINT:ANGLE_UNITS, ...) in t.kinds and t.units. A file without model outputs
// leaves t.kinds and t.units empty: every point a marker in mm.
void mark_model_outputs(c3d_info& info, trajectory& t) {
  const std::size_t points = info.point_count;
  // A map, not a nested loop: both lists can be long in a hostile file. Value: the index of the
  // first list that names the label.
  std::unordered_map<std::string_view, std::size_t> computed;
  for (std::size_t k = 0; k < std::size(detail::k_c3d_model_lists); ++k) {
    if (const auto* p = info.parameter("POINT", detail::k_c3d_model_lists[k].list)) {
      for (const auto& s : p->strings) {
        if (!s.empty()) computed.emplace(s, k);
      }
    }
  }
  info.model_output.assign(points, 0);
  if (computed.empty()) return;
  std::vector<std::size_t> list_of(points, std::size(detail::k_c3d_model_lists));
  bool any = false;
  for (std::size_t i = 0; i < points; ++i) {
    const auto it = computed.find(t.labels[i]);
    if (it == computed.end()) continue;
    info.model_output[i] = 1;
    list_of[i] = it->second;
    any = true;
  }
  if (!any) return;
  t.kinds.assign(points, channel_kind::marker);
  t.units.assign(points, "mm");
  for (std::size_t i = 0; i < points; ++i) {
    if (list_of[i] == std::size(detail::k_c3d_model_lists)) continue;
    const auto& list = detail::k_c3d_model_lists[list_of[i]];
    t.kinds[i] = list.kind;
    const auto* u = info.parameter("POINT", list.units_parameter);
    t.units[i] = u != nullptr && !u->strings.empty() && !u->strings[0].empty()
                     ? u->strings[0]
                     : std::string(list.default_unit);
  }
}

// POINT:UNITS into t.original_units; returns the factor from stored values to millimetres.
double point_units_to_mm(const c3d_info& info, trajectory& t) {
  double to_mm = 1;
  if (const auto* u = info.parameter("POINT", "UNITS"); u != nullptr && !u->strings.empty()) {
    t.original_units = u->strings[0];
    if (auto f = detail::mm_per_unit(t.original_units)) {
      to_mm = *f;
    } else {
      t.warnings.push_back("unknown POINT:UNITS '" + t.original_units + "'; values kept as stored");
    }
  } else {
    t.original_units = "mm";
    t.warnings.push_back("no POINT:UNITS; assuming mm");
  }
  return to_mm;
}

// The samples of `frames` frames from byte data_at, decoded for the file's processor type.
// Markers are converted to millimetres (`to_mm`); model outputs keep their own unit.
void read_samples(std::span<const std::uint8_t> in, std::size_t data_at, std::uint64_t frames,
                  double to_mm, c3d_info& info, trajectory& t) {
  const std::size_t points = info.point_count;
  t.resize(std::size_t(frames));
  if (points == 0 || frames == 0) return;
  std::vector<double> to_unit(points, to_mm);
  for (std::size_t i = 0; i < points; ++i) {
    if (is_model_output(t.kind(i))) to_unit[i] = 1;
  }
  const std::uint8_t* data = in.data() + data_at;
  const bool is_float = info.storage == c3d_storage::float32;
  const double scale = std::abs(info.point_scale);
  switch (info.processor) {
    case c3d_processor::intel:
      decode_points<c3d_processor::intel>(is_float, data, t.frames, points, info.frame_bytes,
                                          scale, to_unit.data(), t, info.missing);
      break;
    case c3d_processor::dec:
      decode_points<c3d_processor::dec>(is_float, data, t.frames, points, info.frame_bytes,
                                        scale, to_unit.data(), t, info.missing);
      break;
    case c3d_processor::mips:
      decode_points<c3d_processor::mips>(is_float, data, t.frames, points, info.frame_bytes,
                                         scale, to_unit.data(), t, info.missing);
      break;
  }
}

// The analog channels: ANALOG:USED channels of header word 3 / USED samples per frame, after
// the points of each frame, stored as the points are (int16 words, unsigned under ANALOG:FORMAT
// "UNSIGNED", or floats), kept as stored with their labels, scales and offsets.
void read_analog(std::span<const std::uint8_t> in, std::size_t data_at, std::uint64_t frames,
                 const c3d_info& info, trajectory& t) {
  const std::size_t words = info.analog_words_per_frame;
  const std::size_t channels = info.analog_channels;
  if (words == 0) return;
  if (channels == 0 || words % channels != 0) {
    t.warnings.push_back("header word 3 gives " + num(words) +
                         " analog values per frame, which ANALOG:USED (" + num(channels) +
                         ") does not divide into channels; the analog data is not read");
    return;
  }
  analog_set& a = t.analog;
  a.samples_per_frame = std::uint32_t(words / channels);
  const auto rate = real_value(info.parameter("ANALOG", "RATE"));
  if (rate && std::isfinite(*rate) && *rate > 0) {
    a.rate_hz = *rate;
  } else {
    a.rate_hz = t.rate_hz * a.samples_per_frame;
    t.warnings.push_back("no usable ANALOG:RATE; the analog rate is the frame rate times " +
                         num(a.samples_per_frame) + " samples per frame");
  }
  a.labels = continued_strings(info, "ANALOG", "LABELS", channels);
  std::size_t unnamed = 0;
  a.labels.resize(channels);
  for (std::size_t c = 0; c < channels; ++c) {
    if (a.labels[c].empty()) {
      a.labels[c] = "analog_" + std::to_string(c + 1);
      ++unnamed;
    }
  }
  if (unnamed > 0) {
    t.warnings.push_back(num(unnamed) + " of " + num(channels) +
                         " analog channels have no label in ANALOG:LABELS...; named analog_<n>");
  }
  a.descriptions = continued_strings(info, "ANALOG", "DESCRIPTIONS", channels);
  a.descriptions.resize(channels);
  a.units = continued_strings(info, "ANALOG", "UNITS", channels);
  a.units.resize(channels);
  a.scale = continued_numbers(info, "ANALOG", "SCALE", channels);
  if (a.scale.size() < channels) {
    t.warnings.push_back("ANALOG:SCALE gives " + num(a.scale.size()) + " of " + num(channels) +
                         " channel scales; the others are 1");
    a.scale.resize(channels, 1.0);
  }
  a.offset = continued_numbers(info, "ANALOG", "OFFSET", channels);
  // No ANALOG:OFFSET at all is a file of zero offsets (MACsample); a short list is a warning.
  if (!a.offset.empty() && a.offset.size() < channels) {
    t.warnings.push_back("ANALOG:OFFSET gives " + num(a.offset.size()) + " of " + num(channels) +
                         " channel offsets; the others are 0");
  }
  a.offset.resize(channels, 0.0);
  const auto* format = info.parameter("ANALOG", "FORMAT");
  const bool is_unsigned = format != nullptr && !format->strings.empty() &&
                           detail::iequals(format->strings[0], "UNSIGNED");
  const auto* offset_param = info.parameter("ANALOG", "OFFSET");
  if (is_unsigned && offset_param != nullptr && offset_param->type == c3d_parameter_type::int16) {
    // An unsigned file's offsets are unsigned words too (2048 and 32768 both occur).
    for (double& o : a.offset) {
      if (o < 0) o += 65536.0;
    }
  }
  const auto gen = real_value(info.parameter("ANALOG", "GEN_SCALE"));
  a.general_scale = gen && std::isfinite(*gen) ? *gen : 1.0;

  const bool is_float = info.storage == c3d_storage::float32;
  const std::size_t w = is_float ? 4 : 2;
  const std::size_t skip = 4 * info.point_count * w;
  const decoder dec{info.processor};
  a.stored.resize(std::size_t(frames) * words);
  float* out = a.stored.data();
  for (std::size_t f = 0; f < frames; ++f) {
    const std::uint8_t* p = in.data() + data_at + f * info.frame_bytes + skip;
    for (std::size_t k = 0; k < words; ++k, p += w) {
      if (is_float) {
        *out++ = dec.f32(p);
      } else {
        *out++ = is_unsigned ? float(dec.u16(p)) : float(dec.i16(p));
      }
    }
  }
}

// The parameter section as stored, with the processor that reads its numbers: from its first
// byte up to the data section (the bytes the reader parsed) when the header's data start is
// usable, else its declared blocks (within the file).
void keep_parameters(std::span<const std::uint8_t> in, const header_fields& hf,
                     const c3d_info& info, trajectory& t) {
  std::size_t end = hf.param_at + std::max<std::size_t>(info.parameter_blocks, 1) * k_block;
  if (info.header_data_start > info.parameter_block &&
      (std::size_t(info.header_data_start) - 1) * k_block <= in.size()) {
    end = (std::size_t(info.header_data_start) - 1) * k_block;
  }
  end = std::min(end, in.size());
  t.parameters.format = 1;
  t.parameters.processor = std::uint8_t(info.processor);
  t.parameters.bytes.assign(in.begin() + std::ptrdiff_t(hf.param_at),
                            in.begin() + std::ptrdiff_t(end));
}

}  // namespace

result<c3d_file> read_c3d(std::span<const std::uint8_t> in) {
  c3d_file file;
  c3d_info& info = file.info;
  trajectory& t = file.points;
  info.file_bytes = in.size();
  auto header = read_header(in, info, t.warnings);
  if (!header) return header.err();
  read_parameter_section(in, *header, info, t.warnings);
  if (auto r = reconcile_point_parameters(*header, info, t); !r) return r.err();
  if (auto r = resolve_frame_range(info, t); !r) return r.err();
  auto data_at = resolve_data_start(in, info, t.warnings);
  if (!data_at) return data_at.err();
  choose_point_count(in, *data_at, header->points, info, t.warnings);
  auto frames = frames_to_read(in, *data_at, info, t.warnings);
  if (!frames) return frames.err();
  read_labels(info, t);
  mark_model_outputs(info, t);
  const double to_mm = point_units_to_mm(info, t);
  read_samples(in, *data_at, *frames, to_mm, info, t);
  read_analog(in, *data_at, *frames, info, t);
  keep_parameters(in, *header, info, t);
  return file;
}

}  // namespace knotstream::formats
