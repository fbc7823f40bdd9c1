// `knotstream compress IN -o OUT`: a C3D/TRC recording into a knotstream recording file.
//
// The file is made by the daemon's own session pipeline (daemon/session_pipeline.hpp), so it is
// byte for byte what knotstreamd would spool for the same frames: one way of making records.
// After writing, the file is decoded again and every valid input sample is checked against the
// error bound: a compress that printed a ratio has also proved the bound on this input.
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <memory>

#include "command.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/client/sample_decoder.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/core/units.hpp"
#include "knotstream/daemon/session_pipeline.hpp"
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
  std::string sync_interval = "1s";
  bool quiet = false;
};

void run_compress(const compress_args& a) {
  if (a.mode != "stream") {
    throw command_error("--mode " + a.mode +
                        " has no file format: the offline and sync modes are the paper's "
                        "reference algorithms; `knotstream report` gives their knots and ratios");
  }
  auto bound = parse_length_mm(a.error_bound, 10.0);
  if (!bound) throw command_error("--err: " + bound.err().message);
  if (!(*bound > 0)) throw command_error("--err must be positive");
  auto latency = parse_duration(a.max_latency);
  if (!latency) throw command_error("--max-latency: " + latency.err().message);
  auto sync = parse_duration(a.sync_interval);
  if (!sync) throw command_error("--sync-interval: " + sync.err().message);

  auto t = formats::load_recording(a.input);
  if (!t) throw command_error(t.err().describe());
  if (t->frames == 0 || t->marker_count() == 0) throw command_error(a.input + ": no frames or no markers");

  daemon::pipeline_config pc;
  pc.error_bound_mm = *bound;
  pc.max_latency = *latency;
  pc.sync_interval = std::chrono::duration_cast<std::chrono::milliseconds>(*sync);
  daemon::source_identity id;
  id.labels = t->labels;
  id.rate_hz = t->rate_hz;
  id.device_model = "file";
  id.device_serial = std::filesystem::path(a.input).filename().string();
  auto pipeline = daemon::session_pipeline::create(pc, id);
  if (!pipeline) throw command_error("codec: " + pipeline.err().describe());

  std::vector<std::uint8_t> file;
  protocol::encode_file_header(file);
  std::vector<daemon::logged_record> out;
  const std::uint64_t base = t->first_frame > 0 ? static_cast<std::uint64_t>(t->first_frame) : 0;
  for (std::size_t i = 0; i < t->frames; ++i) {
    frame f = t->frame_at(i);
    f.counter = base + i;
    f.device_time_us = static_cast<std::uint64_t>(double(i) * 1e6 / t->rate_hz);
    pipeline->push(f, 0, out);
  }
  pipeline->finish(protocol::end_reason::source_ended, out);
  for (const auto& r : out) file.insert(file.end(), r.bytes->begin(), r.bytes->end());

  std::ofstream os(a.output, std::ios::binary | std::ios::trunc);
  if (!os) throw command_error("cannot create " + a.output);
  os.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  os.close();
  if (!os) throw command_error("writing " + a.output + " failed");

  // Prove the bound on this input with the decoder, reading the file just written.
  auto decoded = read_recording_as_trajectory(a.output);
  const auto err = codec::compare(*t, decoded.trajectory, *bound);
  const auto& c = pipeline->counters();
  if (!a.quiet) {
    const double raw = double(t->frames) * double(t->marker_count()) * 12.0;
    fmt::print("{}: {} frames x {} markers at {:.3f} Hz ({:.1f} s), ErrLim {} mm, max latency {}\n",
               a.input, t->frames, t->marker_count(), t->rate_hz, t->duration_s(), *bound, a.max_latency);
    fmt::print("  knots {}  records {}  syncs {}  gaps {}\n", c.knots, c.records, c.syncs, c.gaps);
    fmt::print("  {} bytes written ({:.1f}x smaller than float32 xyz: {:.0f} bytes)\n", file.size(),
               raw / double(file.size()), raw);
    fmt::print("  decoded back: max error {:.4f} mm, rms {:.4f} mm over {} valid samples, {} violations\n",
               err.max_mm, err.rms_mm, err.samples, err.violations);
  }
  if (err.violations != 0 || err.validity_mismatches != 0) {
    throw command_error(fmt::format("error bound violated: {} samples over {} mm, {} validity mismatches",
                                    err.violations, *bound, err.validity_mismatches), 3);
  }
}

void setup_compress(CLI::App& app) {
  auto a = std::make_shared<compress_args>();
  auto* cmd = app.add_subcommand("compress", "Compress a C3D or TRC recording into a knotstream recording file");
  cmd->add_option("input", a->input, "C3D or TRC recording")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "knotstream recording file to write (.ksr)")->required();
  cmd->add_option("--err", a->error_bound, "error bound ErrLim: 0.5cm, 5mm (a bare number is cm)")->capture_default_str();
  cmd->add_option("--mode", a->mode, "stream (the live codec); offline and sync exist only in `report`")
      ->check(CLI::IsMember({"stream", "offline", "sync"}))
      ->capture_default_str();
  cmd->add_option("--max-latency", a->max_latency, "every sample is covered by knots within this")->capture_default_str();
  cmd->add_option("--sync-interval", a->sync_interval, "restart points this often")->capture_default_str();
  cmd->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  cmd->callback([a] { run_compress(*a); });
}

KNOTSTREAM_REGISTER_COMMAND("compress", setup_compress);

}  // namespace
}  // namespace knotstream::tools
