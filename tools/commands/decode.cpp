// `knotstream decode FILE -o OUT`: reconstruct every frame of a knotstream recording and write it
// as C3D, TRC or CSV (by extension). Samples the stream marks missing (gaps) stay missing.
#include <fmt/format.h>

#include <memory>

#include "command.hpp"
#include "knotstream/formats/load.hpp"
#include "recording_io.hpp"

namespace knotstream::tools {
namespace {

struct decode_args {
  std::string input;
  std::string output;
  bool quiet = false;
};

void run_decode(const decode_args& a) {
  auto d = read_recording_as_trajectory(a.input);
  if (auto r = formats::save_recording(d.trajectory, a.output); !r) throw command_error(r.err().describe());
  if (!a.quiet) {
    std::size_t valid = 0;
    for (auto v : d.trajectory.valid) valid += v;
    fmt::print("{}: {} records -> {} frames x {} markers at {:.3f} Hz, {} valid samples -> {}\n", a.input,
               d.records, d.trajectory.frames, d.trajectory.marker_count(), d.trajectory.rate_hz, valid, a.output);
    if (d.discarded_bytes) fmt::print("  {} bytes after the last complete record were discarded (file cut short)\n", d.discarded_bytes);
    if (d.dropped_frames) fmt::print("  {} device frames were dropped before encoding (DROP records)\n", d.dropped_frames);
    if (d.skipped_records) fmt::print("  {} session records were skipped (SKIP records)\n", d.skipped_records);
  }
}

void setup_decode(CLI::App& app) {
  auto a = std::make_shared<decode_args>();
  auto* cmd = app.add_subcommand("decode", "Decode a knotstream recording to C3D, TRC or CSV");
  cmd->add_option("input", a->input, "knotstream recording file")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "output file: .c3d, .trc or .csv")->required();
  cmd->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  cmd->callback([a] { run_decode(*a); });
}

KNOTSTREAM_REGISTER_COMMAND("decode", setup_decode);

}  // namespace
}  // namespace knotstream::tools
