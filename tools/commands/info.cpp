// `knotstream info FILE`: what a motion-capture engineer needs to know about a recording.
//
// Each file kind has a describer that turns the file into a report (common trajectory facts,
// format-specific details as ordered key/value pairs, lists such as a recording's gaps, per-marker
// gaps, warnings); the report is then printed as text or JSON. A new kind of file adds one
// describer to k_describers and nothing else.
#include <fmt/core.h>

#include <algorithm>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "command.hpp"
#include "knotstream/codec/descriptor.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/csv.hpp"
#include "knotstream/formats/trc.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "recording_io.hpp"

namespace {

namespace fs = std::filesystem;
namespace fmts = knotstream::formats;
using json = nlohmann::ordered_json;

struct marker_row {
  std::string label;
  std::size_t valid = 0;
  std::size_t samples = 0;
  bool model_output = false;
  knotstream::channel_kind kind = knotstream::channel_kind::marker;
  std::string unit = "mm";
};

// A list in the report (a recording's gaps, drops, ...): objects for JSON, lines for text.
struct section {
  std::string name;
  json items = json::array();
  std::vector<std::string> lines;
};

struct report {
  std::string format;
  double rate_hz = 0;
  std::size_t frames = 0;
  std::int64_t first_frame = 0;
  std::string units;
  json details = json::object();   // format-specific, in display order
  json parameters = json::array(); // optional full listing (C3D groups)
  std::vector<section> sections;   // optional lists, after the details
  std::vector<marker_row> markers;
  std::vector<std::string> warnings;
  std::optional<std::string> incomplete;  // why the file is not whole: info exits 4
  std::optional<knotstream::session::compression_ratio> ratio;  // a knotstream recording's
};

void add_trajectory(report& r, const knotstream::trajectory& t) {
  r.rate_hz = t.rate_hz;
  r.frames = t.frames;
  r.first_frame = t.first_frame;
  r.units = t.original_units;
  r.warnings = t.warnings;
  r.markers.resize(t.marker_count());
  json kinds = json::object();
  for (std::size_t m = 0; m < t.marker_count(); ++m) {
    auto& row = r.markers[m];
    row.label = t.labels[m];
    row.samples = t.frames;
    row.kind = t.kind(m);
    row.unit = t.unit(m);
    row.model_output = knotstream::is_model_output(row.kind);
    const std::string key = fmt::format("{} ({})", knotstream::to_string(row.kind), row.unit);
    kinds[key] = kinds.value(key, 0) + 1;
  }
  for (std::size_t f = 0; f < t.frames; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) r.markers[m].valid += t.is_valid(f, m) ? 1 : 0;
  }
  // Each kind with its unit: a joint angle is in degrees, whatever POINT:UNITS says.
  r.details["channels"] = kinds;
  const auto& a = t.analog;
  if (a.channel_count() > 0) {
    r.details["analog"] = fmt::format("{} channels at {} Hz ({} per frame), {} samples each", a.channel_count(),
                                      a.rate_hz, a.samples_per_frame, a.sample_count());
  } else {
    r.details["analog"] = "none";
  }
  if (!t.parameters.empty()) r.details["parameter_section_bytes"] = t.parameters.bytes.size();
}

json parameter_json(const fmts::c3d_parameter& p) {
  json j;
  j["name"] = p.name;
  j["type"] = int(p.type);
  j["dims"] = p.dims;
  if (p.type == fmts::c3d_parameter_type::character) {
    j["values"] = p.strings;
  } else {
    j["values"] = p.numbers;
  }
  if (!p.description.empty()) j["description"] = p.description;
  return j;
}

std::string describe_frames(const std::optional<std::uint64_t>& v) {
  return v ? std::to_string(*v) : std::string("absent");
}

std::vector<std::uint8_t> read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw knotstream::tools::command_error(path.string() + ": cannot open", knotstream::exit_code::no_input);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

knotstream::result<report> describe_c3d(const fs::path& path) {
  const auto bytes = read_all(path);
  auto r = fmts::read_c3d(bytes);
  if (!r) return r.err();
  const auto& info = r->info;
  report out;
  out.format = "C3D";
  add_trajectory(out, r->points);
  auto& d = out.details;
  d["processor"] = fmt::format("{} ({})", fmts::to_string(info.processor), int(info.processor));
  d["storage"] = std::string(fmts::to_string(info.storage));
  d["point_scale"] = info.point_scale;
  d["points"] = info.point_count;
  d["model_outputs"] = std::count(info.model_output.begin(), info.model_output.end(), 1);
  d["analog_channels"] = info.analog_channels;
  d["analog_rate_hz"] = info.analog_rate_hz;
  d["analog_values_per_frame"] = info.analog_words_per_frame;
  d["header_frames"] = fmt::format("{}..{}", info.header_first_frame, info.header_last_frame);
  d["point_frames_parameter"] = describe_frames(info.parameter_frames);
  if (info.trial_start_field || info.trial_end_field) {
    d["trial_fields"] = fmt::format("{}..{}", describe_frames(info.trial_start_field),
                                    describe_frames(info.trial_end_field));
  }
  d["frames_in_file"] = info.frames_in_file;
  d["parameter_block"] = info.parameter_block;
  d["data_start_block"] = info.data_start_block;
  d["header_data_start"] = info.header_data_start;
  d["point_data_start_parameter"] =
      info.parameter_data_start ? std::to_string(*info.parameter_data_start) : "absent";
  d["missing_residual_negative"] = info.missing.residual_negative;
  d["missing_nan"] = info.missing.nan_coordinate;
  d["missing_all_zero"] = info.missing.all_zero;
  d["file_bytes"] = info.file_bytes;
  std::string groups;
  for (const auto& g : info.groups) groups += (groups.empty() ? "" : ", ") + g.name;
  d["groups"] = groups;
  for (const auto& g : info.groups) {
    json jg;
    jg["group"] = g.name;
    if (!g.description.empty()) jg["description"] = g.description;
    jg["parameters"] = json::array();
    for (const auto& p : g.parameters) jg["parameters"].push_back(parameter_json(p));
    out.parameters.push_back(std::move(jg));
  }
  return out;
}

knotstream::result<report> describe_trc(const fs::path& path) {
  const auto bytes = read_all(path);
  auto r = fmts::read_trc({reinterpret_cast<const char*>(bytes.data()), bytes.size()});
  if (!r) return r.err();
  report out;
  out.format = "TRC";
  add_trajectory(out, r->points);
  auto& d = out.details;
  d["path_file_type"] = r->info.path_file_type;
  d["camera_rate_hz"] = r->info.camera_rate_hz;
  d["declared_frames"] = r->info.declared_frames;
  d["declared_markers"] = r->info.declared_markers;
  d["data_rows"] = r->info.data_rows;
  return out;
}

std::string hex(std::span<const std::uint8_t> bytes) {
  std::string out;
  for (auto b : bytes) out += fmt::format("{:02x}", b);
  return out;
}

std::string utc_text(std::int64_t utc_ns) {
  const std::time_t secs = static_cast<std::time_t>(utc_ns / 1'000'000'000);
  std::tm tm{};
  if (gmtime_r(&secs, &tm) == nullptr) return std::to_string(utc_ns) + " ns";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03}Z", buf, (utc_ns / 1'000'000) % 1000);
}

// A knotstream recording (docs/protocol.md §7): its session, source, codec, what it holds and
// whether it is whole. Read with the same decoder as `decode`.
knotstream::result<report> describe_csv(const fs::path& path) {
  const auto bytes = read_all(path);
  auto r = fmts::read_csv({reinterpret_cast<const char*>(bytes.data()), bytes.size()});
  if (!r) return r.err();
  report out;
  out.format = "CSV";
  add_trajectory(out, *r);
  return out;
}

knotstream::result<report> describe_recording(const fs::path& path) {
  namespace proto = knotstream::protocol;
  using knotstream::tools::to_text;
  const auto scan = knotstream::tools::scan_recording(path);
  // Nothing readable: a file with a valid header is damaged from its first record on; without
  // one it is not a recording (the reader says so).
  if (scan.records == 0 && scan.corruption) {
    return knotstream::make_error(
        (knotstream::tools::looks_like_recording(path) ? "corrupt before its first whole record: " : "") +
        scan.corruption->describe());
  }
  report out;
  out.format = "knotstream recording";
  out.units = "mm";
  auto& d = out.details;
  const proto::descriptor* desc = scan.descriptors.empty() ? nullptr : &scan.descriptors.front();
  if (desc != nullptr) {
    // A file of several sessions (a daemon restarted under its recorder): the trajectory facts
    // are its first session's, and the session list and a warning say so.
    add_trajectory(out, scan.sessions.front().trajectory);
    out.units = "mm";
    d["session"] = hex(desc->session);
    d["sessions"] = scan.sessions.size();
    d["source_model"] = desc->device_model;
    d["source_serial"] = desc->device_serial;
    d["epochs"] = scan.descriptors.size();
    d["error_bound_mm"] = desc->error_bound_mm;
    if (!desc->channels.empty()) {
      // The bound each kind of channel is held to, in its own unit.
      json bounds = json::object();
      for (const auto& ch : desc->channels)
        bounds[fmt::format("{} ({})", knotstream::to_string(ch.kind), ch.unit)] = ch.error_bound;
      d["error_bounds"] = bounds;
    }
    // knotstreamd's sources (the serial and USB devices) deliver marker positions only.
    if (scan.sessions.front().trajectory.analog.channel_count() == 0) d["analog"] = "none (the source has no analog channels)";
    if (auto c = knotstream::codec::parse_descriptor(desc->codec_descriptor)) {
      d["codec_version"] = int(c->version);
      d["spline_kind"] = to_text(c->kind);
      d["position_step_mm"] = c->position_step_mm;
      d["tangent_step_mm_per_frame"] = c->tangent_step();
      d["max_latency_frames"] = c->max_latency_frames;
      if (desc->rate_hz > 0) d["max_latency_ms"] = 1000.0 * double(c->max_latency_frames) / desc->rate_hz;
      d["batch_frames"] = c->batch_frames;
    } else {
      out.warnings.push_back("codec descriptor: " + c.err().describe());
    }
  } else {
    out.warnings.push_back("no DESCRIPTOR record: nothing to decode");
  }
  // Frames the KNOTS records declare final, in every session (each numbers its frames on its
  // own): the frames decode writes.
  std::uint64_t frames_complete = 0, frames_not_final = 0;
  for (const auto& s : scan.sessions) {
    frames_complete += s.frames_complete();
    frames_not_final += s.frames_not_final;
  }
  if (desc != nullptr) d["frames_complete"] = frames_complete;
  // Decoded past the last final frame of a session without END: not presented as samples.
  if (frames_not_final > 0) d["frames_not_final"] = frames_not_final;
  d["knots"] = scan.knots;
  d["knot_payload_bytes"] = scan.knot_payload_bytes;
  d["file_bytes"] = scan.file_size;
  if (desc != nullptr) {
    out.ratio = knotstream::session::measure_ratio(frames_complete, desc->labels.size(), scan.file_size,
                                                   scan.knot_payload_bytes, scan.analog_values);
  }
  d["records"] = scan.records;
  json by_type = json::object();
  for (const auto& [type, n] : scan.records_by_type) by_type[proto::to_string(type)] = n;
  d["records_by_type"] = by_type;
  json bytes_by_type = json::object();
  std::uint64_t in_records = 0;
  for (const auto& [type, n] : scan.bytes_by_type) {
    bytes_by_type[proto::to_string(type)] = n;
    in_records += n;
  }
  // What is not in any record: the file header and, in version 2, the blocks' lengths and CRCs.
  bytes_by_type["framing"] = scan.complete_size - std::min(scan.complete_size, in_records);
  d["bytes_by_type"] = bytes_by_type;
  d["format_version"] = scan.version;
  if (scan.first_seq) {
    d["first_seq"] = *scan.first_seq;
    d["last_seq"] = *scan.last_seq;
  }
  // TIME records map frames to UTC; 0 means the writer had no clock (a file made by compress).
  if (scan.first_time && scan.first_time->utc_ns > 0) d["start_utc"] = utc_text(scan.first_time->utc_ns);
  if (scan.last_time && scan.last_time->utc_ns > 0) d["last_time_utc"] = utc_text(scan.last_time->utc_ns);
  std::uint64_t gap_frames = 0, dropped = 0, skipped = 0;
  for (const auto& g : scan.gaps) gap_frames += g.frame_end - g.frame_begin;
  for (const auto& x : scan.drops) dropped += x.frame_end - x.frame_begin;
  for (const auto& x : scan.skips) skipped += x.seq_end - x.seq_begin;
  d["gaps"] = scan.gaps.size();
  d["gap_frames"] = gap_frames;
  d["dropped_frames"] = dropped;
  d["device_events"] = scan.device_events.size();
  d["sync_points"] = scan.sync_points.size();
  d["skipped_records"] = skipped;
  d["index"] = scan.has_index;
  if (scan.end) {
    d["end_reason"] = to_text(scan.end->reason);
    d["end_frames_in"] = scan.end->frames_in;
    d["end_frames_dropped"] = scan.end->frames_dropped;
    d["end_knot_records"] = scan.end->knot_records;
    d["end_payload_bytes"] = scan.end->payload_bytes;
  }
  d["complete_bytes"] = scan.complete_size;
  d["discarded_bytes"] = scan.discarded_bytes;
  // Whole, cut short, corrupt, or merely without END (a spool file being written or rotated).
  std::string ending = "clean";
  if (scan.corruption) {
    ending = "corrupt";
    out.incomplete = fmt::format("corrupt after byte {}: {}", scan.complete_size, scan.corruption->describe());
  } else if (scan.discarded_bytes > 0) {
    ending = "truncated";
    out.incomplete = fmt::format("truncated: cut short {} bytes into a record after byte {}", scan.discarded_bytes,
                                 scan.complete_size);
  } else if (!scan.end && scan.stopped) {
    // Closed by `knotstream record` before the session's END: whole, and it says where and why.
    ending = "stopped";
    d["stopped"] = knotstream::client::describe(*scan.stopped);
  } else if (!scan.end) {
    ending = "no_end";
    out.incomplete = fmt::format("no END record: the session goes on after byte {}", scan.complete_size);
  }
  d["ending"] = ending;
  if (out.incomplete) out.warnings.push_back(*out.incomplete);
  if (scan.codec_error) out.warnings.push_back("codec: " + scan.codec_error->describe());
  if (scan.undecoded_batches > 0) {
    out.warnings.push_back(fmt::format("{} KNOTS records could not be decoded (no SYNC before them)",
                                       scan.undecoded_batches));
  }

  const auto label = [&](std::uint16_t channel) {
    return desc != nullptr && channel < desc->labels.size() ? desc->labels[channel] : "#" + std::to_string(channel);
  };
  section gaps{"gap_list", json::array(), {}};
  for (const auto& g : scan.gaps) {
    gaps.items.push_back({{"channel", g.channel}, {"label", label(g.channel)}, {"frame_begin", g.frame_begin},
                          {"frame_end", g.frame_end}, {"epoch", g.epoch}});
    gaps.lines.push_back(fmt::format("{} frames {} to {} ({} frames)", label(g.channel), g.frame_begin,
                                     g.frame_end - 1, g.frame_end - g.frame_begin));
  }
  section drops{"dropped_ranges", json::array(), {}};
  for (const auto& x : scan.drops) {
    drops.items.push_back({{"frame_begin", x.frame_begin}, {"frame_end", x.frame_end}, {"reason", to_text(x.reason)}});
    drops.lines.push_back(fmt::format("frames {} to {} ({} frames): {}", x.frame_begin, x.frame_end - 1,
                                      x.frame_end - x.frame_begin, to_text(x.reason)));
  }
  section events{"device_event_list", json::array(), {}};
  for (const auto& e : scan.device_events) {
    events.items.push_back({{"seq", e.seq}, {"kind", to_text(e.kind)}, {"frame", e.frame}, {"text", e.text}});
    events.lines.push_back(fmt::format("frame {}: {}{}", e.frame, to_text(e.kind), e.text.empty() ? "" : ": " + e.text));
  }
  section skips{"skip_list", json::array(), {}};
  for (const auto& x : scan.skips) {
    skips.items.push_back({{"seq_begin", x.seq_begin}, {"seq_end", x.seq_end}, {"reason", to_text(x.reason)}});
    skips.lines.push_back(fmt::format("records {} to {} ({}): {}", x.seq_begin, x.seq_end - 1,
                                      x.seq_end - x.seq_begin, to_text(x.reason)));
  }
  section sessions{"session_list", json::array(), {}};
  for (std::size_t i = 0; i < scan.sessions.size(); ++i) {
    const auto& s = scan.sessions[i];
    const auto ended = knotstream::tools::how_it_ended(scan, i);
    sessions.items.push_back({{"session", i + 1},
                              {"id", hex(s.descriptor.session)},
                              {"first_frame", s.descriptor.first_frame},
                              {"frames", s.trajectory.frames},
                              {"frames_not_final", s.frames_not_final},
                              {"records", s.records},
                              {"first_seq", s.first_seq.value_or(0)},
                              {"last_seq", s.last_seq.value_or(0)},
                              {"epochs", s.epochs},
                              {"ended", ended}});
    if (scan.sessions.size() < 2) continue;  // one session: the details say it all
    const std::string frames =
        s.trajectory.frames == 0 ? std::string("no frames")
                                 : fmt::format("frames {} to {} ({} frames)", s.descriptor.first_frame,
                                               s.descriptor.first_frame + s.trajectory.frames - 1, s.trajectory.frames);
    sessions.lines.push_back(fmt::format(
        "{}: id {}, {}, records {} to {}: {}{}", i + 1, hex(s.descriptor.session), frames,
        s.first_seq.value_or(0), s.last_seq.value_or(0), ended,
        s.frames_not_final > 0 ? fmt::format("; {} frames never final, not decoded", s.frames_not_final) : ""));
  }
  if (scan.sessions.size() > 1) {
    std::string cut;
    for (std::size_t i = 0; i < scan.sessions.size(); ++i) {
      const auto& s = scan.sessions[i];
      if (s.end || i + 1 == scan.sessions.size()) continue;
      cut += fmt::format("; session {} has no END (its daemon died){}", i + 1,
                         s.frames_not_final > 0
                             ? fmt::format(": {} of its frames were never final, not decoded", s.frames_not_final)
                             : "");
    }
    out.warnings.push_back(fmt::format(
        "the file spans {} sessions (the daemon was restarted under the recorder){}; frames, markers and missing "
        "above are session 1's; decode --session K writes one, --session all each",
        scan.sessions.size(), cut));
  }
  section syncs{"sync_point_list", json::array(), {}};
  for (const auto& x : scan.sync_points) {
    syncs.items.push_back({{"seq", x.seq}, {"frame", x.frame}, {"offset", x.offset}});
    syncs.lines.push_back(fmt::format("frame {} (record {}, byte {})", x.frame, x.seq, x.offset));
  }
  for (auto* sec : {&sessions, &gaps, &drops, &events, &skips, &syncs}) out.sections.push_back(std::move(*sec));
  return out;
}

struct describer {
  const char* extension;  // lower case, with the dot
  knotstream::result<report> (*describe)(const fs::path&);
};

constexpr describer k_describers[] = {
    {".c3d", describe_c3d},
    {".trc", describe_trc},
    {".csv", describe_csv},
    {".ksr", describe_recording},
    {".knrec", describe_recording},  // the daemon's spool files
};

double share(std::size_t missing, std::size_t total) {
  return total == 0 ? 0.0 : double(missing) / double(total);
}

json to_json(const fs::path& path, const report& r, bool with_parameters) {
  std::size_t samples = 0, valid = 0;
  for (const auto& m : r.markers) {
    samples += m.samples;
    valid += m.valid;
  }
  json j;
  j["file"] = path.string();
  j["format"] = r.format;
  j["rate_hz"] = r.rate_hz;
  j["frames"] = r.frames;
  j["duration_s"] = r.rate_hz > 0 ? double(r.frames) / r.rate_hz : 0.0;
  j["first_frame"] = r.first_frame;
  j["last_frame"] = r.first_frame + std::int64_t(r.frames) - 1;
  j["units"] = r.units;
  j["marker_count"] = r.markers.size();
  j["missing_share"] = share(samples - valid, samples);
  if (r.ratio) {
    j["ratio"] = {{"stored", r.ratio->stored()}, {"payload", r.ratio->payload()}, {"raw_bytes", r.ratio->raw_bytes},
                  {"analog_raw_bytes", r.ratio->analog_raw_bytes}, {"stored_bytes", r.ratio->bytes}, {"payload_bytes", r.ratio->payload_bytes}};
  }
  j["details"] = r.details;
  for (const auto& sec : r.sections) j[sec.name] = sec.items;
  j["markers"] = json::array();
  for (const auto& m : r.markers) {
    json jm;
    jm["label"] = m.label;
    jm["valid"] = m.valid;
    jm["missing"] = m.samples - m.valid;
    jm["missing_share"] = share(m.samples - m.valid, m.samples);
    if (m.model_output) jm["model_output"] = true;
    jm["kind"] = std::string(knotstream::to_string(m.kind));
    jm["unit"] = m.unit;
    j["markers"].push_back(std::move(jm));
  }
  j["warnings"] = r.warnings;
  j["complete"] = !r.incomplete.has_value();
  if (with_parameters) j["parameters"] = r.parameters;
  return j;
}

std::string plain(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_object()) {
    std::string out;
    for (const auto& [key, value] : v.items()) out += (out.empty() ? "" : ", ") + key + " " + plain(value);
    return out;
  }
  return v.dump();
}

// Lines of a section shown in text; --json lists every item.
constexpr std::size_t k_text_section_lines = 20;

void print_text(const fs::path& path, const report& r, bool with_parameters) {
  std::size_t samples = 0, valid = 0, model = 0;
  for (const auto& m : r.markers) {
    samples += m.samples;
    valid += m.valid;
    model += m.model_output ? 1 : 0;
  }
  fmt::print("file:        {}\n", path.string());
  fmt::print("format:      {}\n", r.format);
  fmt::print("rate:        {} Hz\n", r.rate_hz);
  fmt::print("frames:      {} (first {}, last {})\n", r.frames, r.first_frame,
             r.first_frame + std::int64_t(r.frames) - 1);
  fmt::print("duration:    {:.3f} s\n", r.rate_hz > 0 ? double(r.frames) / r.rate_hz : 0.0);
  fmt::print("units:       {} (markers reported in mm; model outputs in their own units)\n", r.units);
  fmt::print("markers:     {}{}\n", r.markers.size(),
             model > 0 ? fmt::format(" ({} model outputs)", model) : "");
  fmt::print("missing:     {:.1f}% of {} samples\n", 100.0 * share(samples - valid, samples), samples);
  if (r.ratio) {
    fmt::print("ratio:       {}: {} bytes of float32 xyz{} over {} stored, {} of knot payload\n",
               knotstream::session::describe(*r.ratio), r.ratio->raw_bytes,
               r.ratio->analog_raw_bytes ? fmt::format(" and {} of float32 analog", r.ratio->analog_raw_bytes) : std::string(),
               r.ratio->bytes, r.ratio->payload_bytes);
  }
  for (const auto& [key, value] : r.details.items()) fmt::print("  {:<28} {}\n", key, plain(value));
  for (const auto& sec : r.sections) {
    if (sec.lines.empty()) continue;
    fmt::print("\n{} ({}):\n", sec.name, sec.lines.size());
    for (std::size_t i = 0; i < sec.lines.size() && i < k_text_section_lines; ++i) fmt::print("  {}\n", sec.lines[i]);
    if (sec.lines.size() > k_text_section_lines) {
      fmt::print("  ... {} more (--json lists all)\n", sec.lines.size() - k_text_section_lines);
    }
  }

  std::size_t width = 5;
  for (const auto& m : r.markers) width = std::max(width, m.label.size());
  fmt::print("\n  {:>4}  {:<{}}  {:>7}  {:>8}\n", "#", "label", width, "valid", "missing");
  for (std::size_t i = 0; i < r.markers.size(); ++i) {
    const auto& m = r.markers[i];
    fmt::print("  {:>4}  {:<{}}  {:>7}  {:>7.1f}%{}\n", i + 1, m.label, width, m.valid,
               100.0 * share(m.samples - m.valid, m.samples),
               m.model_output ? fmt::format("  (model output: {}, {})", knotstream::to_string(m.kind), m.unit) : "");
  }
  if (!r.warnings.empty()) {
    fmt::print("\nwarnings:\n");
    for (const auto& w : r.warnings) fmt::print("  - {}\n", w);
  }
  if (with_parameters) {
    fmt::print("\nparameters:\n");
    for (const auto& g : r.parameters) {
      fmt::print("  {}\n", g["group"].get<std::string>());
      for (const auto& p : g["parameters"]) {
        std::string values = p["values"].dump();
        if (values.size() > 100) values = values.substr(0, 97) + "...";
        fmt::print("    {:<20} {}\n", p["name"].get<std::string>(), values);
      }
    }
  }
}

void setup_info(CLI::App& app) {
  struct options {
    std::string file;
    bool json = false;
    bool parameters = false;
  };
  auto opt = std::make_shared<options>();
  auto* cmd = app.add_subcommand("info", "Describe a recording (.c3d, .trc, .csv, or a knotstream recording .ksr/.knrec): "
                                         "rate, frames, markers and their gaps, storage, units, codec, warnings");
  cmd->add_option("file", opt->file, "recording to describe")->required();
  cmd->add_flag("--json", opt->json, "print JSON instead of text");
  cmd->add_flag("--parameters", opt->parameters, "also list every C3D parameter");
  cmd->footer("Exit status: 0 described; 2 an unknown file type; 4 a file its reader refuses, or a knotstream "
              "recording that is not whole (cut short, corrupt after some records, or without END): described up "
              "to the damage; 5 no such file. The table for every program: docs/operations.md.");
  cmd->callback([opt] {
    const fs::path path = opt->file;
    knotstream::tools::require_input_file(path);
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    // A knotstream recording is known by its header, whatever its name.
    if (knotstream::tools::looks_like_recording(path)) ext = ".ksr";
    const describer* d = nullptr;
    for (const auto& candidate : k_describers) {
      if (ext == candidate.extension) d = &candidate;
    }
    if (d == nullptr) {
      throw knotstream::tools::command_error(path.string() + ": unknown file type '" + ext +
                                                 "' (known: .c3d, .trc, .csv, .ksr, .knrec)",
                                             knotstream::exit_code::usage);
    }
    auto r = d->describe(path);
    if (!r) {
      throw knotstream::tools::command_error(path.string() + ": " + r.err().describe(),
                                             knotstream::exit_code::damaged_input);
    }
    if (opt->json) {
      fmt::print("{}\n", to_json(path, *r, opt->parameters).dump(2));
    } else {
      print_text(path, *r, opt->parameters);
    }
    std::fflush(stdout);
    if (r->incomplete) {
      throw knotstream::tools::command_error(path.string() + ": incomplete recording: " + *r->incomplete,
                                             knotstream::exit_code::damaged_input);
    }
  });
}

KNOTSTREAM_REGISTER_COMMAND("info", setup_info);

}  // namespace
