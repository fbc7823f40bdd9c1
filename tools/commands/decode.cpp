// `knotstream decode FILE -o OUT`: reconstruct every frame of a knotstream recording and write it
// as C3D, TRC or CSV (by extension). Samples the stream marks missing (gaps) stay missing.
#include <fmt/format.h>

#include <memory>

#include "command.hpp"
#include "knotstream/session/bound_check.hpp"
#include "knotstream/formats/load.hpp"
#include "recording_io.hpp"

namespace knotstream::tools {
namespace {

struct decode_args {
  std::string input;
  std::string output;
  std::string reference;
  bool quiet = false;
};

void run_decode(const decode_args& a) {
  require_input_file(a.input);
  if (!a.reference.empty()) require_input_file(a.reference);
  auto d = read_recording_as_trajectory(a.input);
  save_output(d.trajectory, a.output);
  if (!a.quiet) {
    std::size_t valid = 0;
    for (auto v : d.trajectory.valid) valid += v;
    fmt::print("{}: {} records -> {} frames x {} markers at {:.3f} Hz, {} valid samples -> {}\n", a.input,
               d.records, d.trajectory.frames, d.trajectory.marker_count(), d.trajectory.rate_hz, valid, a.output);
    if (d.discarded_bytes) fmt::print("  {} bytes after the last complete record were discarded (file cut short)\n", d.discarded_bytes);
    if (d.dropped_frames) fmt::print("  {} device frames were dropped before encoding (DROP records)\n", d.dropped_frames);
    if (d.skipped_records) fmt::print("  {} session records were skipped (SKIP records)\n", d.skipped_records);
  }
  if (a.reference.empty()) return;
  // Check the recording against the source it was made from, with the bound it carries.
  const auto ref = std::make_unique<trajectory>(load_input(a.reference));
  if (ref->marker_count() != d.trajectory.marker_count() || ref->frames != d.trajectory.frames) {
    throw command_error(fmt::format("{} has {} frames x {} markers, the recording {} x {}", a.reference,
                                    ref->frames, ref->marker_count(), d.trajectory.frames,
                                    d.trajectory.marker_count()),
                        exit_code::out_of_bound);
  }
  // Each channel in its own unit against its own bound (the DESCRIPTOR's channel table).
  const auto e = session::check_bounds(*ref, d.trajectory, d.channels);
  for (const auto& g : e.groups) {
    fmt::print("  against {}: {} {} ({}): max error {:.4f} {} (bound {} {}), rms {:.4f} {} over {} valid samples, "
               "{} violations\n",
               a.reference, g.channels, g.kind == channel_kind::marker ? "markers" : to_string(g.kind), g.unit, g.max,
               g.unit, g.bound, g.unit, g.rms, g.unit, g.samples, g.violations);
  }
  if (e.validity_mismatches != 0) fmt::print("  {} validity mismatches\n", e.validity_mismatches);
  if (e.violations() != 0 || e.validity_mismatches != 0) throw command_error("the recording is not within its bound", exit_code::out_of_bound);
}

void setup_decode(CLI::App& app) {
  auto a = std::make_shared<decode_args>();
  auto* cmd = app.add_subcommand("decode", "Decode a knotstream recording to C3D, TRC or CSV");
  cmd->add_option("input", a->input, "knotstream recording file (.ksr; .knrec, the old name, too)")->required();
  cmd->add_option("-o,--output", a->output,
                  "output file: .c3d, .trc or .csv; a C3D numbers frames from the source's first frame, or from 1")
      ->required();
  cmd->add_option("--reference", a->reference,
                  "compare with the source recording (C3D/TRC) against the recording's error bound; exit 3 if outside");
  cmd->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  cmd->callback([a] { run_decode(*a); });
}

KNOTSTREAM_REGISTER_COMMAND("decode", setup_decode);

}  // namespace
}  // namespace knotstream::tools
