// `knotstream decode FILE -o OUT`: reconstruct every frame of a knotstream recording and write it
// as C3D, TRC or CSV (by extension). Samples the stream marks missing (gaps) stay missing. A file
// that spans several sessions (its daemon was restarted under the recorder) is decoded one
// session at a time (--session K) or each into its own file (--session all); without --session
// it is refused, naming them. Frames no session made final (decoded past the last final frame of
// a session without END) are never written: they are counted and said.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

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
  std::string session;  // "", "all" or a number from 1
};

// OUT with "-K" before its extension: session K's file under --session all.
std::string output_of_session(const std::string& output, std::size_t k) {
  const std::filesystem::path p(output);
  return (p.parent_path() / (p.stem().string() + "-" + std::to_string(k) + p.extension().string())).string();
}

void write_session(const decode_args& a, const decoded_recording& d, const std::string& output) {
  save_output(d.trajectory, output);
  if (a.quiet) return;
  std::size_t valid = 0;
  for (auto v : d.trajectory.valid) valid += v;
  const std::string which = d.sessions > 1 ? fmt::format(" session {} of {}", d.session, d.sessions) : "";
  fmt::print("{}{}: {} records -> {} frames x {} markers at {:.3f} Hz, {} valid samples -> {}\n", a.input, which,
             d.records, d.trajectory.frames, d.trajectory.marker_count(), d.trajectory.rate_hz, valid, output);
  if (d.discarded_bytes) fmt::print("  {} bytes after the last complete record were discarded (file cut short)\n", d.discarded_bytes);
  if (d.dropped_frames) fmt::print("  {} device frames were dropped before encoding (DROP records)\n", d.dropped_frames);
  if (d.skipped_records) fmt::print("  {} session records were skipped (SKIP records)\n", d.skipped_records);
  if (d.frames_not_final > 0) {
    fmt::print("  {} frames of {} were never final ({}): not decoded\n", d.frames_not_final,
               d.sessions > 1 ? fmt::format("session {}", d.session) : std::string("the session"), d.ended);
  }
}

void run_decode(const decode_args& a) {
  require_input_file(a.input);
  if (!a.reference.empty()) require_input_file(a.reference);
  std::optional<std::size_t> pick;  // from 1; none: all (or the only one)
  if (!a.session.empty() && a.session != "all") {
    std::size_t used = 0;
    try {
      pick = std::stoul(a.session, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != a.session.size() || !pick || *pick == 0)
      throw command_error("--session: '" + a.session + "' is not a session number (from 1) or 'all'", exit_code::usage);
  }
  auto sessions = read_recording_sessions(a.input);
  if (sessions.size() > 1 && a.session.empty()) {
    std::string list;
    for (const auto& s : sessions)
      list += fmt::format("{}session {}: {} frames, {}", list.empty() ? "" : "; ", s.session, s.trajectory.frames,
                          s.ended);
    throw command_error(fmt::format("{} spans {} sessions (its daemon was restarted under the recorder): {}; decode "
                                    "one with --session K, or each with --session all (OUT-K{})",
                                    a.input, sessions.size(), list,
                                    std::filesystem::path(a.output).extension().string()),
                        exit_code::usage);
  }
  if (pick && *pick > sessions.size())
    throw command_error(fmt::format("--session {}: {} holds {} session{}", *pick, a.input, sessions.size(),
                                    sessions.size() == 1 ? "" : "s"),
                        exit_code::usage);
  if (!pick && sessions.size() > 1) {
    if (!a.reference.empty()) throw command_error("--reference compares one session: give --session K", exit_code::usage);
    for (const auto& s : sessions) {
      if (s.trajectory.frames == 0) {
        // (A session its daemon lost before any frame was final.)
        fmt::print(stderr, "knotstream: warning: {} session {}: no frame is final ({}): nothing written\n", a.input,
                   s.session, s.ended);
        continue;
      }
      write_session(a, s, output_of_session(a.output, s.session));
    }
    return;
  }
  const auto& d = sessions[pick ? *pick - 1 : 0];
  if (d.trajectory.frames == 0)
    throw command_error(fmt::format("{}: no frame is final ({}): nothing to decode", a.input, d.ended),
                        exit_code::damaged_input);
  write_session(a, d, a.output);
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
  fmt::print("  against {}: {} violations, {} validity mismatches\n", a.reference, e.violations(), e.validity_mismatches);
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
  cmd->add_option("--session", a->session,
                  "a file of several sessions (a daemon restarted under its recorder): decode session K (from 1), "
                  "or 'all', each to OUT with -K before its extension");
  cmd->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  cmd->callback([a] { run_decode(*a); });
}

KNOTSTREAM_REGISTER_COMMAND("decode", setup_decode);

}  // namespace
}  // namespace knotstream::tools
