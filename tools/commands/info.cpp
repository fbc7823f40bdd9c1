// `knotstream info FILE`: what a motion-capture engineer needs to know about a recording.
//
// Each file kind has a describer that turns the file into a report (common trajectory facts,
// format-specific details as ordered key/value pairs, per-marker gaps, warnings); the report is
// then printed as text or JSON. A new kind of file (e.g. knotstream recordings) adds one
// describer to k_describers and nothing else.
#include <fmt/core.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "command.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/trc.hpp"

namespace {

namespace fs = std::filesystem;
namespace fmts = knotstream::formats;
using json = nlohmann::ordered_json;

struct marker_row {
  std::string label;
  std::size_t valid = 0;
  std::size_t samples = 0;
  bool model_output = false;
};

struct report {
  std::string format;
  double rate_hz = 0;
  std::size_t frames = 0;
  std::int64_t first_frame = 0;
  std::string units;
  json details = json::object();   // format-specific, in display order
  json parameters = json::array(); // optional full listing (C3D groups)
  std::vector<marker_row> markers;
  std::vector<std::string> warnings;
};

void add_trajectory(report& r, const knotstream::trajectory& t) {
  r.rate_hz = t.rate_hz;
  r.frames = t.frames;
  r.first_frame = t.first_frame;
  r.units = t.original_units;
  r.warnings = t.warnings;
  r.markers.resize(t.marker_count());
  for (std::size_t m = 0; m < t.marker_count(); ++m) {
    r.markers[m].label = t.labels[m];
    r.markers[m].samples = t.frames;
  }
  for (std::size_t f = 0; f < t.frames; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) r.markers[m].valid += t.is_valid(f, m) ? 1 : 0;
  }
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

knotstream::result<report> describe_c3d(std::span<const std::uint8_t> bytes) {
  auto r = fmts::read_c3d(bytes);
  if (!r) return r.err();
  const auto& info = r->info;
  report out;
  out.format = "C3D";
  add_trajectory(out, r->points);
  for (std::size_t m = 0; m < out.markers.size() && m < info.model_output.size(); ++m) {
    out.markers[m].model_output = info.model_output[m] != 0;
  }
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

knotstream::result<report> describe_trc(std::span<const std::uint8_t> bytes) {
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

struct describer {
  const char* extension;  // lower case, with the dot
  knotstream::result<report> (*describe)(std::span<const std::uint8_t>);
};

constexpr describer k_describers[] = {
    {".c3d", describe_c3d},
    {".trc", describe_trc},
};

std::vector<std::uint8_t> read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw knotstream::tools::command_error(path.string() + ": cannot open");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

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
  j["details"] = r.details;
  j["markers"] = json::array();
  for (const auto& m : r.markers) {
    json jm;
    jm["label"] = m.label;
    jm["valid"] = m.valid;
    jm["missing"] = m.samples - m.valid;
    jm["missing_share"] = share(m.samples - m.valid, m.samples);
    if (m.model_output) jm["model_output"] = true;
    j["markers"].push_back(std::move(jm));
  }
  j["warnings"] = r.warnings;
  if (with_parameters) j["parameters"] = r.parameters;
  return j;
}

std::string plain(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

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
  fmt::print("units:       {} (reported in mm)\n", r.units);
  fmt::print("markers:     {}{}\n", r.markers.size(),
             model > 0 ? fmt::format(" ({} model outputs)", model) : "");
  fmt::print("missing:     {:.1f}% of {} samples\n", 100.0 * share(samples - valid, samples), samples);
  for (const auto& [key, value] : r.details.items()) fmt::print("  {:<28} {}\n", key, plain(value));

  std::size_t width = 5;
  for (const auto& m : r.markers) width = std::max(width, m.label.size());
  fmt::print("\n  {:>4}  {:<{}}  {:>7}  {:>8}\n", "#", "label", width, "valid", "missing");
  for (std::size_t i = 0; i < r.markers.size(); ++i) {
    const auto& m = r.markers[i];
    fmt::print("  {:>4}  {:<{}}  {:>7}  {:>7.1f}%{}\n", i + 1, m.label, width, m.valid,
               100.0 * share(m.samples - m.valid, m.samples), m.model_output ? "  (model output)" : "");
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
  auto* cmd = app.add_subcommand("info", "Describe a recording (.c3d, .trc): rate, frames, "
                                         "markers and their gaps, storage, units, warnings");
  cmd->add_option("file", opt->file, "recording to describe")->required();
  cmd->add_flag("--json", opt->json, "print JSON instead of text");
  cmd->add_flag("--parameters", opt->parameters, "also list every C3D parameter");
  cmd->callback([opt] {
    const fs::path path = opt->file;
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    const describer* d = nullptr;
    for (const auto& candidate : k_describers) {
      if (ext == candidate.extension) d = &candidate;
    }
    if (d == nullptr) {
      throw knotstream::tools::command_error(path.string() + ": unknown file type '" + ext +
                                             "' (known: .c3d, .trc)");
    }
    const auto bytes = read_all(path);
    auto r = d->describe(bytes);
    if (!r) throw knotstream::tools::command_error(path.string() + ": " + r.err().describe());
    if (opt->json) {
      fmt::print("{}\n", to_json(path, *r, opt->parameters).dump(2));
    } else {
      print_text(path, *r, opt->parameters);
    }
  });
}

KNOTSTREAM_REGISTER_COMMAND("info", setup_info);

}  // namespace
