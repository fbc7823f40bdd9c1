// `knotstream report FILES... [--err 1mm,5mm,1cm] [--latency 100ms] [--json] [--no-sync]`: the paper's
// Table 1 for the stream codec and the paper's offline and synchronous algorithms, per file and in
// aggregate: knots, the paper's CR, ratios against float32 xyz (session/compression_ratio.hpp),
// errors, latency and speed. Stream: the file `knotstream compress` writes with its defaults (the
// session pipeline, a SYNC every 10 s) gives the ratio (its size) and the payload ratio (its KNOTS
// payloads); errors and speed are the codec's own run. Offline and sync: the payload ratio of
// their file formats' knot records (knot values on the grid, range coded), whose knots differ
// slightly from the paper's (the greedy measures the spline through rounded values); the paper's
// CR columns are the faithful algorithms on the samples themselves.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "command.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/offline.hpp"
#include "knotstream/core/units.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/session/compression_ratio.hpp"


namespace {

using namespace knotstream;
using nlohmann::json;

struct report_args {
  std::vector<std::string> files;
  std::string err = "0.1cm,0.5cm,1cm,1.5cm,2cm";
  std::string latency = "100ms";
  bool json_out = false;
  bool no_sync = false;
};

struct row {  // one file × bound
  double frames = 0, markers = 0;
  std::uint64_t raw_bytes = 0;  // session::raw_xyz_bytes
  std::uint64_t analog_values = 0;  // analog numbers the file also stores
  // stream: the codec's run (knots, errors, speed) and the file compress writes (bytes)
  double s_knots = 0, s_max = 0, s_rms2 = 0, s_samples = 0, s_lat_ms = 0, enc_s = 0, dec_s = 0;
  std::uint64_t s_file = 0, s_payload = 0;
  std::size_t s_viol = 0;
  // offline / sync: the paper's algorithms (CR), and their file formats (bytes, decoded error)
  double o_knots = 0, o_max = 0, k_frames = 0, k_max = 0;
  double o_file_knots = 0, o_file_max = 0, k_file_knots = 0, k_file_max = 0;
  std::uint64_t o_payload = 0, k_payload = 0;
  std::size_t o_viol = 0, k_viol = 0;
};

// One offline file format run: payload bytes (its knot records, as compress stores them),
// knots, decoded max error and violations (bound, validity).
struct file_mode {
  std::uint64_t payload = 0;
  double knots = 0, max_mm = 0;
  std::size_t violations = 0;
};
file_mode run_file_mode(const trajectory& t, double mm, codec::compress_mode mode) {
  codec::compress_options o;
  o.config.error_bound_mm = mm;
  o.mode = mode;
  auto s = codec::compress_trajectory(t, o);
  if (!s) throw tools::command_error(s.err().describe());
  auto d = codec::decompress_stream(*s, t.frames, t.labels);
  if (!d) throw tools::command_error(d.err().describe());
  const auto e = codec::compare(t, *d, mm);
  std::uint64_t payload = 0;
  for (const auto& r : s->records) payload += r.bytes.size();
  return {payload, double(s->stats.knots), e.max_mm, e.violations + e.validity_mismatches};
}

// What `knotstream compress` writes in stream mode with its defaults (SYNC and seek points every
// 10 s, version 2): file bytes and KNOTS payload bytes.
std::pair<std::uint64_t, std::uint64_t> stream_file_bytes(const std::string& file, const trajectory& t, double mm,
                                                          std::int64_t lat_us) {
  session::pipeline_config pc;
  pc.error_bound_mm = mm;
  pc.max_latency = std::chrono::microseconds(lat_us);
  pc.sync_interval = std::chrono::seconds(10);
  pc.time_interval = pc.sync_interval;
  auto id = session::source_identity::of(t);
  id.device_model = "file";
  id.device_serial = std::filesystem::path(file).filename().string();
  auto f = session::compress_to_recording(t, pc, id);
  if (!f) throw tools::command_error("codec: " + f.err().describe());
  return {f->bytes.size(), f->counters.payload_bytes};
}

session::compression_ratio ratio_of(std::uint64_t raw, std::uint64_t bytes, std::uint64_t payload,
                                    std::uint64_t analog_values = 0) {
  return {raw, bytes, payload, analog_values * session::k_raw_analog_bytes};
}

// The codecs are compared on marker trajectories (the paper's data): model outputs stored as
// points are left out, and said so; the analog data stays, in the file column's bytes and base.
trajectory markers_only(const trajectory& t, const std::string& file) {
  const std::size_t outputs = t.model_output_count();
  if (outputs == 0) return t;
  std::fprintf(stderr, "knotstream report: %s: %zu model outputs (joint angles, moments, ...) left out: the codecs are compared on its %zu markers\n",
               file.c_str(), outputs, t.marker_count() - outputs);
  return t.markers_only();
}

double paper_cr_async(double markers, double frames, double units) { return units > 0 ? (markers + 1) * frames / units : 0; }

// "1mm,0.5cm" (each with its unit) → bounds in cm, the paper's unit, for the table.
std::vector<double> parse_bounds_cm(const std::string& err) {
  std::vector<double> bounds_cm;
  for (std::size_t p = 0; p <= err.size();) {
    const std::size_t q = std::min(err.find(',', p), err.size());
    const auto mm = parse_length_mm(std::string_view(err).substr(p, q - p));
    if (!mm) throw tools::command_error("--err: " + mm.err().message, exit_code::usage);
    if (!(*mm > 0)) throw tools::command_error("--err: every bound must be positive", exit_code::usage);
    bounds_cm.push_back(*mm / 10.0);
    p = q + 1;
  }
  return bounds_cm;
}

// One file at one bound: the row, plus the figures the per-file output shows but the aggregate
// recomputes.
struct bound_result {
  row r;
  double s_rms_mm = 0;           // stream RMS error
  double o_paper_cr = 0;         // the paper's greedy CR for this file
};

bound_result measure_bound(const std::string& file, const trajectory& t, double mm, std::int64_t lat_us, bool no_sync) {
  bound_result out;
  row& r = out.r;
  r.frames = double(t.frames);
  r.markers = double(t.marker_count());
  r.raw_bytes = session::raw_xyz_bytes(t.frames, t.marker_count());
  r.analog_values = t.analog.stored.size();
  codec::compress_options o;
  o.config.error_bound_mm = mm;
  o.config.max_latency = std::chrono::microseconds(lat_us);
  const auto t0 = std::chrono::steady_clock::now();
  auto s = codec::compress_trajectory(t, o);
  const auto t1 = std::chrono::steady_clock::now();
  if (!s) throw tools::command_error(s.err().describe());
  auto d = codec::decompress_stream(*s, t.frames, t.labels);
  const auto t2 = std::chrono::steady_clock::now();
  if (!d) throw tools::command_error(d.err().describe());
  const auto e = codec::compare(t, *d, mm);
  r.s_knots = double(s->stats.knots);
  std::tie(r.s_file, r.s_payload) = stream_file_bytes(file, t, mm, lat_us);
  r.s_max = e.max_mm;
  r.s_rms2 = e.rms_mm * e.rms_mm * double(e.samples);
  r.s_samples = double(e.samples);
  r.s_viol = e.violations + e.validity_mismatches;
  r.s_lat_ms = t.rate_hz > 0 ? double(s->stats.max_latency_frames) * 1000.0 / t.rate_hz : 0;
  r.enc_s = std::chrono::duration<double>(t1 - t0).count();
  r.dec_s = std::chrono::duration<double>(t2 - t1).count();
  out.s_rms_mm = e.rms_mm;
  const auto off = codec::resample_offline(t, mm);
  r.o_knots = double(off.total_knots);
  r.o_max = off.max_error_mm;
  out.o_paper_cr = off.paper_cr;
  const auto of = run_file_mode(t, mm, codec::compress_mode::offline);
  r.o_payload = of.payload;
  r.o_file_knots = of.knots;
  r.o_file_max = of.max_mm;
  r.o_viol = of.violations;
  if (!no_sync) {
    const auto sy = codec::resample_sync(t, mm);
    r.k_frames = double(sy.key_frames.size());
    r.k_max = sy.max_error_mm;
    const auto kf = run_file_mode(t, mm, codec::compress_mode::sync);
    r.k_payload = kf.payload;
    r.k_file_knots = kf.knots;
    r.k_file_max = kf.max_mm;
    r.k_viol = kf.violations;
  }
  return out;
}

// Adds one file's row to the aggregate of its bound.
void accumulate(row& T, const row& r) {
  T.raw_bytes += r.raw_bytes;
  T.analog_values += r.analog_values;
  T.frames += r.frames;
  T.s_knots += r.s_knots;
  T.s_file += r.s_file;
  T.s_payload += r.s_payload;
  T.s_max = std::max(T.s_max, r.s_max);
  T.s_rms2 += r.s_rms2;
  T.s_samples += r.s_samples;
  T.s_viol += r.s_viol;
  T.s_lat_ms = std::max(T.s_lat_ms, r.s_lat_ms);
  T.enc_s += r.enc_s;
  T.dec_s += r.dec_s;
  T.o_knots += r.o_knots;
  T.o_max = std::max(T.o_max, r.o_max);
  T.k_frames += r.k_frames;
  T.o_payload += r.o_payload;
  T.o_file_knots += r.o_file_knots;
  T.o_file_max = std::max(T.o_file_max, r.o_file_max);
  T.o_viol += r.o_viol;
  T.k_payload += r.k_payload;
  T.k_file_knots += r.k_file_knots;
  T.k_file_max = std::max(T.k_file_max, r.k_file_max);
  T.k_viol += r.k_viol;
  T.markers += r.markers * r.frames;  // for the aggregate CR: Σ (N+1)·frames below
}

json bound_json(double err_cm, const bound_result& m, bool no_sync) {
  const row& r = m.r;
  const double slots = r.frames * r.markers;
  const auto s = ratio_of(r.raw_bytes, r.s_file, r.s_payload, r.analog_values);
  const auto o = ratio_of(r.raw_bytes, 0, r.o_payload);
  const auto k = ratio_of(r.raw_bytes, 0, r.k_payload);
  json j = {{"err_cm", err_cm},
          {"raw_bytes", r.raw_bytes},
          {"stream", {{"knots", r.s_knots}, {"paper_cr", paper_cr_async(r.markers, r.frames, 3 * r.s_knots)},
                      {"file_bytes", r.s_file}, {"ratio", s.stored()},
                      {"payload_bytes", r.s_payload}, {"payload_ratio", s.payload()},
                      {"max_error_mm", r.s_max}, {"rms_error_mm", m.s_rms_mm}, {"violations", r.s_viol},
                      {"max_latency_ms", r.s_lat_ms}, {"encode_msamples_s", slots / r.enc_s / 1e6},
                      {"decode_msamples_s", slots / r.dec_s / 1e6}}},
          {"offline", {{"knots", r.o_knots}, {"paper_cr", m.o_paper_cr}, {"max_error_mm", r.o_max},
                       {"file_knots", r.o_file_knots}, {"payload_bytes", r.o_payload},
                       {"payload_ratio", o.payload()}, {"file_max_error_mm", r.o_file_max},
                       {"violations", r.o_viol}}},
          {"sync", {{"key_frames", r.k_frames}, {"paper_cr", r.k_frames > 0 ? r.frames / r.k_frames : 0}, {"max_error_mm", r.k_max},
                    {"file_knots", r.k_file_knots}, {"payload_bytes", r.k_payload},
                    {"payload_ratio", k.payload()}, {"file_max_error_mm", r.k_file_max},
                    {"violations", r.k_viol}}}};
  if (no_sync) j.erase("sync");
  return j;
}

void print_bound_line(double err_cm, const bound_result& m, bool no_sync) {
  const row& r = m.r;
  const auto s = ratio_of(r.raw_bytes, r.s_file, r.s_payload, r.analog_values);
  std::printf("  %4.1f cm  stream %7.0f knots CR %6.2f  file %9llu B ratio %-22s  max %6.3f rms %6.3f mm  "
              "viol %zu  lat %5.1f ms | offline CR %6.2f payload %7.1fx",
              err_cm, r.s_knots, paper_cr_async(r.markers, r.frames, 3 * r.s_knots),
              static_cast<unsigned long long>(r.s_file), session::describe(s).c_str(), r.s_max, m.s_rms_mm, r.s_viol,
              r.s_lat_ms, m.o_paper_cr, ratio_of(r.raw_bytes, 0, r.o_payload).payload());
  // --no-sync measured no sync baseline: print none rather than zeros.
  if (!no_sync) {
    std::printf(" | sync CR %6.2f payload %7.1fx", r.k_frames > 0 ? r.frames / r.k_frames : 0.0,
                ratio_of(r.raw_bytes, 0, r.k_payload).payload());
  }
  std::printf("\n");
}

// The aggregate of every file at one bound (Σ raw over Σ bytes): a JSON entry, and a table line
// unless JSON only.
json aggregate_bound(double err_cm, const row& T, bool print, bool no_sync) {
  // Σ(N+1)·frames = Σ N·frames + Σ frames.
  const double units = T.markers + T.frames;
  const double slots = double(T.raw_bytes / session::k_raw_sample_bytes);
  const double s_cr = T.s_knots > 0 ? units / (3 * T.s_knots) : 0;
  const double o_cr = T.o_knots > 0 ? units / (2 * T.o_knots) : 0;
  const double k_cr = T.k_frames > 0 ? T.frames / T.k_frames : 0;
  const double rms = T.s_samples > 0 ? std::sqrt(T.s_rms2 / T.s_samples) : 0;
  const auto s = ratio_of(T.raw_bytes, T.s_file, T.s_payload, T.analog_values);
  const double o_payload = ratio_of(T.raw_bytes, 0, T.o_payload).payload();
  const double k_payload = ratio_of(T.raw_bytes, 0, T.k_payload).payload();
  if (print) {
    std::printf("  %4.1f cm  %12.0f  %9.2f  %10llu  %7.2fx  %10llu  %8.2fx  %10.3f  %6.3f  %4zu  %10.1f  %8.1f  %8.1f"
                "  %10.2f",
                err_cm, T.s_knots, s_cr, static_cast<unsigned long long>(T.s_file), s.stored(),
                static_cast<unsigned long long>(T.s_payload), s.payload(), T.s_max, rms, T.s_viol, T.s_lat_ms,
                slots / T.enc_s / 1e6, slots / T.dec_s / 1e6, o_cr);
    if (!no_sync) std::printf("  %7.2f", k_cr);
    std::printf("  %15llu  %8.2fx  %7.3f  %4zu", static_cast<unsigned long long>(T.o_payload), o_payload,
                T.o_file_max, T.o_viol);
    if (!no_sync) {
      std::printf("  %12llu  %8.2fx  %7.3f  %4zu", static_cast<unsigned long long>(T.k_payload), k_payload,
                  T.k_file_max, T.k_viol);
    }
    std::printf("\n");
  }
  json j = {{"err_cm", err_cm}, {"raw_bytes", T.raw_bytes}, {"stream_knots", T.s_knots}, {"stream_paper_cr", s_cr},
          {"file_bytes", T.s_file}, {"ratio", s.stored()},
          {"payload_bytes", T.s_payload}, {"payload_ratio", s.payload()}, {"max_error_mm", T.s_max},
          {"rms_error_mm", rms}, {"violations", T.s_viol}, {"max_latency_ms", T.s_lat_ms},
          {"encode_msamples_s", slots / T.enc_s / 1e6}, {"decode_msamples_s", slots / T.dec_s / 1e6},
          {"offline_paper_cr", o_cr}, {"sync_paper_cr", k_cr},
          {"offline_payload_bytes", T.o_payload}, {"offline_payload_ratio", o_payload},
          {"offline_file_knots", T.o_file_knots}, {"offline_max_error_mm", T.o_file_max},
          {"offline_violations", T.o_viol}, {"sync_payload_bytes", T.k_payload},
          {"sync_payload_ratio", k_payload},
          {"sync_file_knots", T.k_file_knots}, {"sync_max_error_mm", T.k_file_max},
          {"sync_violations", T.k_viol}};
  if (no_sync) {
    for (const char* key : {"sync_paper_cr", "sync_payload_bytes", "sync_payload_ratio", "sync_file_knots",
                            "sync_max_error_mm", "sync_violations"}) {
      j.erase(key);
    }
  }
  return j;
}
void run_report(const report_args& a) {
  const std::vector<double> bounds_cm = parse_bounds_cm(a.err);
  const auto latency = parse_duration(a.latency);
  if (!latency) throw tools::command_error("--max-latency: " + latency.err().message, exit_code::usage);
  const std::int64_t lat_us = latency->count();
  json out = json::object();
  out["latency_us"] = lat_us;
  out["files"] = json::array();
  std::vector<row> total(bounds_cm.size());
  // Every input is there before the first one is measured (a corpus takes tens of seconds).
  for (const auto& file : a.files) tools::require_input_file(file);
  for (std::size_t i = 0; i < a.files.size(); ++i) {
    const std::string& file = a.files[i];
    // A corpus takes tens of seconds: say which file is being measured.
    std::fprintf(stderr, "knotstream report: %s (%zu of %zu)\n", file.c_str(), i + 1, a.files.size());
    const trajectory t = markers_only(tools::load_input(file), file);
    tools::print_reader_warnings(file, t.warnings);
    json jf = {{"file", file}, {"frames", t.frames}, {"markers", t.marker_count()}, {"rate_hz", t.rate_hz}, {"bounds", json::array()}};
    for (std::size_t b = 0; b < bounds_cm.size(); ++b) {
      const auto m = measure_bound(file, t, bounds_cm[b] * 10, lat_us, a.no_sync);
      accumulate(total[b], m.r);
      jf["bounds"].push_back(bound_json(bounds_cm[b], m, a.no_sync));
      if (!a.json_out) {
        if (b == 0) std::printf("%s  (%zu frames, %zu markers, %.3f Hz)\n", file.c_str(), t.frames, t.marker_count(), t.rate_hz);
        print_bound_line(bounds_cm[b], m, a.no_sync);
      }
    }
    out["files"].push_back(jf);
  }
  out["aggregate"] = json::array();
  if (!a.json_out) {
    std::printf("\nAggregate over %zu files (latency %lld us)\n", a.files.size(), static_cast<long long>(lat_us));
    std::printf("  bound   stream knots  stream CR  file bytes   ratio   payload B  payload ratio  max err mm  rms mm  viol  max lat ms"
                "  enc Ms/s  dec Ms/s  offline CR%s  offline payload B  payload   max mm  viol%s\n",
                a.no_sync ? "" : "  sync CR", a.no_sync ? "" : "  sync payload B  payload   max mm  viol");
  }
  for (std::size_t b = 0; b < bounds_cm.size(); ++b)
    out["aggregate"].push_back(aggregate_bound(bounds_cm[b], total[b], !a.json_out, a.no_sync));
  if (a.json_out) std::printf("%s\n", out.dump(2).c_str());
  for (const auto& T : total)
    if (T.s_viol + T.o_viol + T.k_viol != 0) throw tools::command_error("error-bound violations found", exit_code::out_of_bound);
}

void setup_report(CLI::App& app) {
  auto args = std::make_shared<report_args>();
  auto* cmd = app.add_subcommand("report", "Compression report (the paper's Table 1): stream, offline and sync modes");
  cmd->add_option("files", args->files, "C3D, TRC or CSV recordings")->required();
  cmd->add_option("--err", args->err, "error bounds, comma-separated, each with its unit (e.g. 1mm,0.5cm)");
  cmd->add_option("--max-latency,--latency", args->latency, "stream latency bound (e.g. 100ms)");
  cmd->add_flag("--json", args->json_out, "print JSON instead of tables");
  cmd->add_flag("--no-sync", args->no_sync, "skip the synchronous baseline (slow on large files)");
  cmd->callback([args] { run_report(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("report", setup_report);

}  // namespace
