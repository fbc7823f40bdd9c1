// `knotstream compress IN -o OUT`: a C3D/TRC recording into a knotstream recording file.
//
// --mode offline|sync: the paper's greedy or the sync baseline on the whole recording, written as
// the same recording file (DESCRIPTOR whose codec descriptor has a natural-cubic spline kind,
// KNOTS carrying whole channels, END), decoded by the same readers.
//
// Stream mode: the file is made by the daemon's own session pipeline (knotstream/session/session_pipeline.hpp), so it is
// byte for byte what knotstreamd would spool for the same frames: one way of making records.
// After writing, the file is decoded again and every valid input sample is checked against the
// error bound: a compress that printed a ratio has also proved the bound on this input.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include "command.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/bound_check.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/core/units.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/recording.hpp"
#include "recording_io.hpp"

namespace knotstream::tools {
namespace {

struct compress_args {
  std::string input;
  std::string output;
  std::string error_bound = "0.5cm";
  std::string mode = "stream";
  std::string max_latency = "100ms";
  std::string sync_interval = "10s";
  int file_version = protocol::k_recording_version;
  int codec_version = codec::k_codec_version;
  /// --err-angle and its kin, as typed (empty: the default of session::model_output_bounds).
  std::string model_bounds[std::size(k_channel_kinds)];
  bool quiet = false;
};

// The model outputs' bounds: the defaults, with those given on the command line.
session::model_output_bounds model_bounds_of(const compress_args& a) {
  session::model_output_bounds b;
  for (std::size_t i = 0; i < std::size(k_channel_kinds); ++i) {
    const channel_kind k = k_channel_kinds[i];
    if (a.model_bounds[i].empty() || b.of(k) == nullptr) continue;
    auto q = parse_bound(a.model_bounds[i], k);
    if (!q) throw command_error("--err-" + std::string(to_string(k)) + ": " + q.err().message, exit_code::usage);
    if (!(q->value > 0)) throw command_error("--err-" + std::string(to_string(k)) + " must be positive", exit_code::usage);
    *b.of(k) = *q;
  }
  return b;
}

std::string describe_quantity(const quantity& q) {
  return fmt::format("{}{}{}", q.value, q.unit.empty() ? "" : " ", q.unit);
}

// What was written, for the summary.
struct written {
  std::vector<std::uint8_t> file;
  std::uint64_t knots = 0, records = 0, syncs = 0, gaps = 0, payload_bytes = 0;
};

protocol::recording_options file_options(const compress_args& a) {
  protocol::recording_options o;
  o.version = static_cast<std::uint16_t>(a.file_version);
  if (auto sync = parse_duration(a.sync_interval)) o.seek_interval_s = double(sync->count()) / 1e6;
  return o;
}

// The offline modes: one DESCRIPTOR, the codec's payloads as KNOTS, END. No SYNC (a whole-channel
// payload has no restart point) and no GAP (the decoder reports missing samples from the runs).
written write_offline(const compress_args& a, const trajectory& t, double bound_mm, codec::compress_mode mode) {
  // The whole trial, as in stream mode: model outputs through the codec in units of their bound
  // (the channel table), the source's parameters and analog data in their own records.
  session::pipeline_config pc;
  pc.error_bound_mm = bound_mm;
  pc.model_bounds = model_bounds_of(a);
  const auto id = session::source_identity::of(t);
  auto table = session::channel_table(pc, id);
  if (!table) throw command_error(table.err().describe(), exit_code::usage);
  trajectory scaled;
  const trajectory* input = &t;
  if (!table->empty()) {
    scaled = t;
    for (std::size_t f = 0; f < t.frames; ++f)
      for (std::size_t c = 0; c < t.marker_count(); ++c) {
        const double k = std::ldexp(1.0, (*table)[c].scale_exponent);
        auto& p = scaled.positions_mm[scaled.index(f, c)];
        p = vec3{p.x * k, p.y * k, p.z * k};
      }
    input = &scaled;
  }
  codec::compress_options o;
  o.config.error_bound_mm = bound_mm;
  o.mode = mode;
  auto s = codec::compress_trajectory(*input, o);
  if (!s) throw command_error("codec: " + s.err().describe());
  const std::uint64_t base = t.first_frame > 0 ? static_cast<std::uint64_t>(t.first_frame) : 0;
  written w;
  protocol::recording_writer writer(file_options(a));
  writer.begin(w.file);
  std::uint64_t seq = 0;
  auto append = [&](const protocol::message& m) {
    if (auto r = writer.append(m, w.file); !r) throw command_error("writing the recording: " + r.err().describe());
    ++w.records;
  };
  protocol::descriptor d;
  d.seq = seq++;
  d.rate_hz = t.rate_hz;
  d.first_frame = base;
  d.error_bound_mm = bound_mm;
  d.device_model = "file";
  d.device_serial = std::filesystem::path(a.input).filename().string().substr(0, 255);
  d.labels = t.labels;
  for (auto& l : d.labels) l = l.substr(0, 255);
  d.codec_descriptor = s->descriptor;
  if (!table->empty()) {
    d.position_units = protocol::units::per_channel;
    d.channels = *table;
  }
  append(d);
  if (!id.parameters.empty()) {
    protocol::parameters p;
    p.seq = seq++;
    p.format = id.parameters.format;
    p.processor = id.parameters.processor;
    p.section = id.parameters.bytes;
    append(p);
  }
  if (!id.analog.channels.empty()) {
    auto setup = id.analog;
    setup.seq = seq++;
    append(setup);
    for (auto& r : session::analog_records(t, base, static_cast<std::size_t>(std::max(1.0, std::round(10 * t.rate_hz))))) {
      r.seq = seq++;
      append(r);
    }
  }
  std::uint64_t payload_bytes = 0;
  for (std::size_t i = 0; i < s->records.size(); ++i) {
    protocol::knots k;
    k.seq = seq++;
    k.frame_begin = base;
    // Frames are final once the last payload is in.
    k.frame_end = i + 1 == s->records.size() ? base + t.frames : base;
    k.payload = s->records[i].bytes;
    payload_bytes += k.payload.size();
    w.knots += s->records[i].knots;
    append(k);
  }
  protocol::end e;
  e.seq = seq++;
  e.reason = protocol::end_reason::source_ended;
  e.frames_in = t.frames;
  e.knot_records = s->records.size();
  e.payload_bytes = payload_bytes;
  w.payload_bytes = payload_bytes;
  append(e);
  writer.flush(w.file);
  return w;
}

written write_stream(const compress_args& a, const trajectory& t, double bound_mm) {
  auto latency = parse_duration(a.max_latency);
  if (!latency) throw command_error("--max-latency: " + latency.err().message, exit_code::usage);
  auto sync = parse_duration(a.sync_interval);
  if (!sync) throw command_error("--sync-interval: " + sync.err().message, exit_code::usage);
  session::pipeline_config pc;
  pc.error_bound_mm = bound_mm;
  pc.max_latency = *latency;
  pc.codec_version = static_cast<std::uint8_t>(a.codec_version);
  pc.sync_interval = std::chrono::duration_cast<std::chrono::milliseconds>(*sync);
  // A file has no clock to correlate (its device times follow from the rate): a TIME record at
  // each restart point is enough for a reader that seeks.
  pc.time_interval = pc.sync_interval;
  pc.model_bounds = model_bounds_of(a);
  auto id = session::source_identity::of(t);
  id.device_model = "file";
  id.device_serial = std::filesystem::path(a.input).filename().string();
  auto rec = session::compress_to_recording(t, pc, id, file_options(a));
  if (!rec) throw command_error(rec.err().describe(), exit_code::usage);
  written w;
  w.file = std::move(rec->bytes);
  const auto& c = rec->counters;
  w.knots = c.knots;
  w.records = c.records;
  w.syncs = c.syncs;
  w.gaps = c.gaps;
  w.payload_bytes = c.payload_bytes;
  return w;
}

void run_compress(const compress_args& a) {
  auto bound = parse_length_mm(a.error_bound);
  if (!bound) throw command_error("--err: " + bound.err().message, exit_code::usage);
  if (!(*bound > 0)) throw command_error("--err must be positive", exit_code::usage);
  // Checked before the input is read, so that a typo costs nothing.
  for (const auto* d : {&a.max_latency, &a.sync_interval}) {
    if (auto ok = parse_duration(*d); !ok) {
      throw command_error((d == &a.max_latency ? "--max-latency: " : "--sync-interval: ") + ok.err().message,
                          exit_code::usage);
    }
  }

  const auto t = std::make_unique<trajectory>(load_input(a.input));
  // A file cut short is compressed up to where it ends, never silently: the reader's warnings
  // are printed as `convert` and `info` print them (even with -q: they are not success chatter).
  print_reader_warnings(a.input, t->warnings);
  if (t->frames == 0 || (t->marker_count() == 0 && t->analog.channel_count() == 0)) {
    throw command_error(a.input + ": no frames, or no markers and no analog channels", exit_code::damaged_input);
  }
  if (!(t->rate_hz > 0)) throw command_error(a.input + ": no frame rate", exit_code::damaged_input);
  // Analog channels alone are a session of zero channels, whose KNOTS make the frames final; the
  // offline and sync payloads carry whole channels (at least one), so they have none to give.
  if (t->marker_count() == 0 && a.mode != "stream") {
    throw command_error(a.input + ": analog channels alone (no markers) compress in stream mode only, not --mode " +
                            a.mode,
                        exit_code::usage);
  }

  const written w = a.mode == "stream"    ? write_stream(a, *t, *bound)
                    : a.mode == "offline" ? write_offline(a, *t, *bound, codec::compress_mode::offline)
                                          : write_offline(a, *t, *bound, codec::compress_mode::sync);
  const auto& file = w.file;
  std::ofstream os(a.output, std::ios::binary | std::ios::trunc);
  if (!os) throw command_error("cannot create " + a.output);
  os.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  os.close();
  if (!os) throw command_error("writing " + a.output + " failed");

  // Prove the bound on this input with the decoder, reading the file just written: each channel
  // in its own unit against its own bound, and the analog data and parameters kept exactly.
  auto decoded = read_recording_as_trajectory(a.output);
  const auto check = session::check_bounds(*t, decoded.trajectory, decoded.channels);
  const bool analog_kept = decoded.trajectory.analog.identical(t->analog);
  const bool parameters_kept = decoded.trajectory.parameters == t->parameters;
  if (!a.quiet) {
    const auto ratio =
        session::measure_ratio(t->frames, t->marker_count(), file.size(), w.payload_bytes, t->analog.stored.size());
    fmt::print("{}: {} frames x {} channels at {:.3f} Hz ({:.1f} s), ErrLim {} mm, mode {}{}\n", a.input,
               t->frames, t->marker_count(), t->rate_hz, t->duration_s(), *bound, a.mode,
               a.mode == "stream" ? ", max latency " + a.max_latency : std::string());
    fmt::print("  knots {}  records {}  syncs {}  gaps {}\n", w.knots, w.records, w.syncs, w.gaps);
    // The ratio of what is stored (the file's bytes), with the knot payload's beside it.
    fmt::print("  {} bytes written, {} of knot payload: ratio {} against {} bytes of float32 xyz{}\n", file.size(),
               w.payload_bytes, session::describe(ratio), ratio.raw_bytes,
               ratio.analog_raw_bytes ? fmt::format(" and {} of float32 analog", ratio.analog_raw_bytes) : std::string());
    for (const auto& g : check.groups) {
      fmt::print("  decoded back: {} {} ({}): max error {:.4f} {}, rms {:.4f} {} over {} valid samples, bound {} {}, "
                 "{} violations\n",
                 g.channels, g.kind == channel_kind::marker ? "markers" : to_string(g.kind), g.unit, g.max, g.unit,
                 g.rms, g.unit, g.samples, g.bound, g.unit, g.violations);
    }
    if (const auto n = t->analog.channel_count(); n > 0) {
      const auto it = decoded.bytes_by_type.find(protocol::record_type::analog);
      const std::uint64_t stored = it == decoded.bytes_by_type.end() ? 0 : it->second;
      const std::uint64_t raw = t->analog.stored.size() * sizeof(float);
      fmt::print("  analog: {} channels at {:.3f} Hz, {} samples each, {} bytes in ANALOG records for {} of float32 "
                 "({:.2f}x), {}\n",
                 n, t->analog.rate_hz, t->analog.sample_count(), stored, raw, stored ? double(raw) / double(stored) : 0.0,
                 analog_kept ? "lossless (checked)" : "NOT kept");
    } else {
      fmt::print("  analog: none in the input\n");
    }
    if (!t->parameters.empty())
      fmt::print("  parameters: {} bytes of the source's parameter section, {}\n", t->parameters.bytes.size(),
                 parameters_kept ? "kept byte for byte (checked)" : "NOT kept");
  }
  if (check.violations() != 0 || check.validity_mismatches != 0) {
    throw command_error(fmt::format("error bound violated: {} samples over their channel's bound, {} validity mismatches",
                                    check.violations(), check.validity_mismatches),
                        exit_code::out_of_bound);
  }
  if (!analog_kept || !parameters_kept) {
    throw command_error(std::string("the file written does not give back the input's ") +
                            (!analog_kept ? "analog data" : "parameter section") + " exactly",
                        exit_code::failure);
  }
}

void setup_compress(CLI::App& app) {
  auto a = std::make_shared<compress_args>();
  auto* cmd = app.add_subcommand("compress", "Compress a C3D, TRC or CSV recording into a knotstream recording file");
  cmd->add_option("input", a->input, "C3D, TRC or CSV recording")->required();
  cmd->add_option("-o,--output", a->output, "knotstream recording file to write (.ksr)")->required();
  cmd->add_option("--err", a->error_bound, "error bound ErrLim of the markers, with its unit (um, mm, cm or m): 0.5cm, 5mm")->capture_default_str();
  cmd->add_option("--mode", a->mode,
                  "stream (the live codec), offline (the paper's greedy) or sync (shared key frames); "
                  "offline and sync see the whole recording")
      ->check(CLI::IsMember({"stream", "offline", "sync"}))
      ->capture_default_str();
  cmd->add_option("--max-latency", a->max_latency, "stream mode: every sample is covered by knots within this")->capture_default_str();
  cmd->add_option("--sync-interval", a->sync_interval, "stream mode: restart (seek) points this often")->capture_default_str();
  cmd->add_option("--file-version", a->file_version,
                  "recording format: 2 (compact, the default) or 1 (what knotstream 0.1 reads)")
      ->check(CLI::IsMember({1, 2}))
      ->capture_default_str();
  cmd->add_option("--codec-version", a->codec_version,
                  "stream mode: codec layout version (docs/codec-format.md): 3 (the default), or 2 or 1 "
                  "for decoders that read no later one")
      ->check(CLI::Range(int(codec::k_codec_oldest_version), int(codec::k_codec_version)))
      ->capture_default_str();
  {
    const session::model_output_bounds defaults;
    for (std::size_t i = 0; i < std::size(k_channel_kinds); ++i) {
      const channel_kind k = k_channel_kinds[i];
      if (defaults.of(k) == nullptr) continue;
      cmd->add_option("--err-" + std::string(to_string(k)), a->model_bounds[i],
                      fmt::format("bound of {} channels (model outputs), in {} (default {})",
                                  to_string(k), bound_units(k), describe_quantity(*defaults.of(k))));
    }
  }
  cmd->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  cmd->callback([a] { run_compress(*a); });
}

KNOTSTREAM_REGISTER_COMMAND("compress", setup_compress);

}  // namespace
}  // namespace knotstream::tools
