// `knotstream record HOST:PORT -o FILE`: the remote recorder. Subscribes as `record`, writes every
// session record to a recording file, reconnects with backoff and resumes, so an interrupted
// recording is identical to an uninterrupted one. A live status line on stderr, a summary at the end
// of what the file holds (read back from it). Stopped before the session's END (--duration, SIGINT,
// SIGTERM) it closes the file with its stop (client/recorder_stop.hpp), so the file is whole and
// `record --append` continues it; only a crash leaves a file cut short.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "client_session.hpp"
#include "command.hpp"
#include "knotstream/client/recorder_stop.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "recording_io.hpp"

namespace {

using namespace knotstream;
using clock_type = std::chrono::steady_clock;

struct record_args {
  tools::server_args server;
  std::string output;
  std::string name = "knotstream-record";
  bool append = false;
  bool force = false;
  bool quiet = false;
  double duration_s = 0;
};

// What the recording holds so far. Every session record written goes through account(); with
// --append the records already in the file do too, so the figures describe the whole file. The
// summary at the end is a fresh progress over the file as read back.
struct progress {
  double rate_hz = 0;
  std::size_t markers = 0;
  std::uint64_t first_frame = 0;
  std::uint64_t frames_end = 0;  // KNOTS frame_end of the newest batch
  std::optional<std::uint64_t> last_seq;  // of the newest session record
  std::uint64_t records = 0;
  std::uint64_t knot_records = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t skipped = 0;            // records the file lacks, as its SKIPs state ...
  std::uint64_t skipped_late_join = 0;  // ... of which before the recorder joined
  std::uint64_t dropped_frames = 0;
  std::uint64_t gaps = 0;
  std::optional<protocol::end> end;
  bool have_descriptor = false;
  // The knot count is inside the codec's batches: decoding them also proves they decode.
  session::sample_decoder decoder;
  std::vector<session::decoded_frame> scratch;
  std::optional<error> decode_error;

  [[nodiscard]] std::uint64_t frames() const { return frames_end - std::min(frames_end, first_frame); }
  [[nodiscard]] std::uint64_t knots() const { return decoder.stats().knots; }
  [[nodiscard]] double duration_s() const { return rate_hz > 0 ? double(frames()) / rate_hz : 0.0; }
  // The file's ratio and its payload's (the figures `compress` and `info` print).
  [[nodiscard]] session::compression_ratio ratio(std::uint64_t file_bytes) const {
    return session::measure_ratio(frames(), markers, file_bytes, payload_bytes);
  }

  // Records that are not the session's (STATS, INDEX) are only counted.
  void account(const protocol::record& r) {
    const auto& m = r.body;
    ++records;
    const auto seq = protocol::session_seq(m);
    if (!seq && !std::holds_alternative<protocol::skip>(m)) return;
    if (seq) last_seq = seq;
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      rate_hz = d->rate_hz;
      markers = d->labels.size();
      if (!have_descriptor) first_frame = d->first_frame;
      have_descriptor = true;
    } else if (const auto* k = std::get_if<protocol::knots>(&m)) {
      ++knot_records;
      payload_bytes += k->payload.size();
      frames_end = k->frame_end;
    } else if (const auto* s = std::get_if<protocol::skip>(&m)) {
      skipped += s->seq_end - s->seq_begin;
      if (s->reason == protocol::skip_reason::late_join) skipped_late_join += s->seq_end - s->seq_begin;
    } else if (const auto* d = std::get_if<protocol::drop>(&m)) {
      dropped_frames += d->frame_end - d->frame_begin;
    } else if (std::holds_alternative<protocol::gap>(m)) {
      ++gaps;
    } else if (const auto* e = std::get_if<protocol::end>(&m)) {
      end = *e;
    }
    if (auto ok = decoder.on_record(r, scratch); !ok && !decode_error) decode_error = ok.err();
    scratch.clear();
  }
};

// One line of what a recording holds.
std::string summary_line(const std::string& path, const progress& p, std::uint64_t file_bytes) {
  std::string skipped = fmt::format("{} records skipped", p.skipped);
  if (p.skipped_late_join > 0) skipped += fmt::format(" ({} before the recorder joined)", p.skipped_late_join);
  return fmt::format("{}: {} records, {} frames x {} markers ({:.1f} s at {:.1f} Hz), {} knots in {} KNOTS records, "
                     "{} gaps, {} device frames dropped, {}, {} bytes: ratio {}",
                     path, p.records, p.frames(), p.markers, p.duration_s(), p.rate_hz, p.knots(), p.knot_records,
                     p.gaps, p.dropped_frames, skipped, file_bytes, session::describe(p.ratio(file_bytes)));
}

client::stop_reason stop_reason_of(const tools::session_outcome& o) {
  if (!o.interrupted) return client::stop_reason::duration;
  return o.signal == SIGTERM ? client::stop_reason::terminate : client::stop_reason::interrupt;
}

void run_record(const record_args& a) {
  auto o = tools::make_client_options(a.server, a.name, protocol::role::recorder, protocol::delivery::record);
  client::recording_file_writer file;
  bool file_open = false;
  progress p;
  const bool existing = std::filesystem::exists(a.output);
  if (existing && !a.append && !a.force) {
    throw tools::command_error(a.output + " exists: --append continues that recording, --force replaces it",
                               exit_code::usage);
  }
  if (a.append && existing) {
    // Account for what the file holds; open_append then cuts off a partial tail, if any.
    auto read = client::read_recording_file(a.output, [&](const protocol::record& r) { p.account(r); });
    if (!read) throw tools::command_error(a.output + ": " + read.err().describe(), exit_code::damaged_input);
    if (p.end) {
      // The session is over and the file has its END: there is nothing left to receive.
      std::printf("%s: already complete (the session's END is in the file); nothing to append\n", a.output.c_str());
      return;
    }
    auto state = file.open_append(a.output);
    if (!state) throw tools::command_error(a.output + ": " + state.err().describe(), exit_code::damaged_input);
    if (state->last_seq()) o.resume_state = *state;
    file_open = true;
    if (read->stopped && !a.quiet) {
      std::fprintf(stderr, "%s: %s; continuing\n", a.output.c_str(), client::describe(*read->stopped).c_str());
    }
  }

  tools::client_session session(o);
  tools::server_counters server;
  std::string state = "connecting";
  std::optional<std::string> failure;
  client::client_handler h;
  // A new file is created once a knotstream server has answered: a wrong address leaves none
  // (and --force replaces the old file only then).
  h.on_welcome = [&](const protocol::welcome&) {
    if (file_open || failure) return;
    if (auto r = file.create(a.output); !r) {
      failure = a.output + ": " + r.err().describe();
      session.stop();
      return;
    }
    file_open = true;
  };
  h.on_record = [&](const protocol::record& r) {
    if (server.update(r) || !file_open) return;
    const auto& m = r.body;
    if (!protocol::session_seq(m) && !std::holds_alternative<protocol::skip>(m)) return;
    if (auto w = file.append(m, r.flags); !w) {
      failure = "writing " + a.output + ": " + w.err().describe();
      session.stop();
      return;
    }
    p.account(r);
  };
  // On a terminal the status line rewrites itself; in a log, one line a tick.
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  const char* rewind = tty ? "\r\033[K" : "";
  h.on_state = [&](client::connection_state s, const std::string& why) {
    state = client::to_string(s);
    if (!a.quiet) std::fprintf(stderr, "%s%s: %s\n", rewind, client::to_string(s), why.c_str());
  };

  const auto t0 = clock_type::now();
  tools::rate_meter frame_rate(t0), knot_rate(t0);
  const auto tick = [&](clock_type::duration elapsed) {
    if (file_open) {
      if (auto f = file.flush(); !f && !failure) failure = "writing " + a.output + ": " + f.err().describe();
    }
    session.request_stats();
    const auto now = clock_type::now();
    const double fps = frame_rate.per_second(p.frames(), now);
    const double kps = knot_rate.per_second(p.knots(), now);
    if (!a.quiet) {
      // Lag: how long the next record for this recorder has waited in the daemon (its STATS).
      const std::string lag = server.empty() ? std::string("-") : fmt::format("{:.0f}", server.get("client.lag_ms"));
      const std::string line = fmt::format(
          "{}  {:7.1f} s  {:8} frames  {:6.0f} frames/s  {:7.0f} knots/s  ratio {:5.1f}  lag {:>5} ms{}", state,
          p.duration_s(), p.frames(), fps, kps, p.ratio(file.size()).stored(), lag,
          p.skipped > 0 ? fmt::format("  skipped {}", p.skipped) : "");
      std::fprintf(stderr, "%s%s%s", rewind, line.c_str(), tty ? "" : "\n");
    }
    return !(a.duration_s > 0 && std::chrono::duration<double>(elapsed).count() >= a.duration_s);
  };
  const auto outcome = session.run(std::move(h), std::chrono::milliseconds(500), tick);
  if (!a.quiet && tty) std::fprintf(stderr, "%s", rewind);

  if (!outcome.connected) {
    // No knotstream server answered: nothing was received, no file was created, and a file
    // being appended to is as it was (without a second INDEX).
    if (file_open) (void)file.close(false);
    const std::string why = outcome.last_problem.empty() ? outcome.reason : outcome.last_problem;
    std::string what = "cannot record";
    if (outcome.interrupted) {
      what = outcome.signal == SIGTERM ? "terminated before connecting" : "interrupted before connecting";
    } else if (outcome.requested) {
      what = fmt::format("not connected within --duration {:g} s", a.duration_s);
    }
    throw tools::command_error(fmt::format("{}: {}: {}; nothing recorded", a.server.endpoint, what, why),
                               exit_code::peer_failure);
  }

  if (outcome.failed() && !failure) failure = outcome.reason;
  // Stopped the normal way before the session's END: the file says so, and is whole.
  if (file_open && !failure && outcome.requested && !outcome.end_received) {
    const client::recorder_stop stop{stop_reason_of(outcome), p.frames_end > 0 ? p.frames_end : p.first_frame,
                                     p.last_seq};
    if (auto w = file.append(client::to_stats(stop)); !w) failure = "writing " + a.output + ": " + w.err().describe();
  }
  if (file_open) {
    if (auto r = file.close(); !r && !failure) failure = "closing " + a.output + ": " + r.err().describe();
  }

  // The summary is what the file holds, read back from it (and proves it reads back whole).
  progress whole;
  auto back = client::read_recording_file(a.output, [&](const protocol::record& r) { whole.account(r); });
  if (!back) {
    if (!failure) failure = "reading back " + a.output + ": " + back.err().describe();
  } else {
    std::printf("%s\n", summary_line(a.output, whole, back->file_size).c_str());
    if (back->corruption && !failure) {
      failure = a.output + " does not read back: " + back->corruption->describe();
    } else if (back->discarded_bytes > 0 && !failure) {
      failure = fmt::format("{} does not read back whole: {} bytes after the last complete record", a.output,
                            back->discarded_bytes);
    }
    if (whole.end) {
      std::printf("%s\n", fmt::format("session ended ({}): {} frames in, {} dropped, {} KNOTS records, {} payload bytes",
                                      tools::to_text(whole.end->reason), whole.end->frames_in,
                                      whole.end->frames_dropped, whole.end->knot_records, whole.end->payload_bytes)
                              .c_str());
    } else if (back->stopped) {
      std::printf("%s: the session goes on (knotstream record --append continues the file)\n",
                  client::describe(*back->stopped).c_str());
    }
    if (whole.decode_error) {
      std::fprintf(stderr, "knotstream: warning: %s: the codec refused a record (%s); the file holds it as received\n",
                   a.output.c_str(), whole.decode_error->describe().c_str());
    }
  }
  if (failure) throw tools::command_error(*failure);
}

void setup_record(CLI::App& app) {
  auto args = std::make_shared<record_args>();
  auto* cmd = app.add_subcommand("record", "Record a knotstreamd session to a file (lossless; reconnects and resumes)");
  tools::add_server_options(cmd, args->server);
  cmd->add_option("-o,--output", args->output, "recording file to write")->required();
  cmd->add_option("--name", args->name, "client name shown in the daemon's logs");
  auto* append = cmd->add_flag("--append", args->append, "continue an existing recording (resumes after its last record)");
  cmd->add_flag("--force", args->force, "replace an existing file")->excludes(append);
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0 = until the session ends)");
  cmd->add_flag("-q,--quiet", args->quiet, "no status line");
  cmd->footer(
      "Stopped before the session's END (--duration, Ctrl-C, SIGTERM), the file closes with the recorder's stop: "
      "whole, and --append continues it. A server that cannot be reached at first, or is not a knotstream server, "
      "is an error after a few attempts; a session that was running is reconnected without bound.");
  cmd->callback([args] { run_record(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("record", setup_record);

}  // namespace
