// `knotstream record HOST:PORT -o FILE`: the remote recorder. Subscribes as `record`, writes every
// session record to a recording file, reconnects with backoff and resumes, so an interrupted
// recording is identical to an uninterrupted one. A live status line on stderr, a summary at the end
// of what the file holds (read back from it). Stopped before the session's END (--duration, SIGINT,
// SIGTERM) it closes the file with its stop (client/recorder_stop.hpp), so the file is whole and
// `record --append` continues it; only a crash leaves a file cut short. A disk that refuses writes
// (full) is reported at once; what arrives meanwhile is held in memory and written when the disk
// has room again, for --disk-wait at most: then the recorder stops, the file whole up to its last
// complete record, and exits 1 without a summary of success.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>

#include "client_session.hpp"
#include "command.hpp"
#include "knotstream/client/recorder_stop.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/core/units.hpp"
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
  std::string disk_wait = "5min";
};

// The most held in memory while the disk refuses writes (docs/operations.md): past it the
// recorder stops as when --disk-wait runs out.
constexpr std::uint64_t k_max_held_bytes = std::uint64_t{256} << 20;
// How often the writes are tried again, and the status line drawn.
constexpr auto k_tick = std::chrono::milliseconds(500);

// A signal while the recorder waits for the disk after the session (no client_session runs then).
volatile std::sig_atomic_t g_signal_while_draining = 0;
extern "C" void on_signal_while_draining(int sig) { g_signal_while_draining = sig; }

// "1.2 MB"-style sizes for the messages about held bytes.
std::string bytes_text(std::uint64_t n) {
  if (n < 10'000) return fmt::format("{} bytes", n);
  if (n < 10'000'000) return fmt::format("{:.1f} kB", double(n) / 1e3);
  return fmt::format("{:.1f} MB", double(n) / 1e6);
}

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
  const auto disk_wait = parse_duration(a.disk_wait);
  if (!disk_wait) throw tools::command_error("--disk-wait: " + disk_wait.err().message, exit_code::usage);
  // A file size limit (ulimit -f) is a write error like a full disk, not a signal that kills us.
  std::signal(SIGXFSZ, SIG_IGN);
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

  // Every flush's result, where it happens: a refused write is said at once, whatever -q; the
  // bytes are held and written again each tick, until the disk takes them or the wait runs out.
  std::optional<clock_type::time_point> refused_since;
  std::string refused_why;
  const auto write_out = [&](clock_type::time_point now) {
    if (!file_open || failure) return;
    const auto f = file.flush();
    if (f) {
      if (refused_since) {
        std::fprintf(stderr, "%sknotstream: %s: written again after %.1f s; nothing that was held is lost\n", rewind,
                     a.output.c_str(), std::chrono::duration<double>(now - *refused_since).count());
        refused_since.reset();
      }
      return;
    }
    refused_why = f.err().describe();
    if (!refused_since) {
      refused_since = now;
      std::fprintf(stderr,
                   "%sknotstream: warning: %s; the file is whole up to byte %llu: holding what arrives in memory and "
                   "writing again every %.1f s, for --disk-wait %s at most\n",
                   rewind, refused_why.c_str(), static_cast<unsigned long long>(file.written_size()),
                   std::chrono::duration<double>(k_tick).count(), a.disk_wait.c_str());
    }
    const bool too_long = now - *refused_since >= *disk_wait;
    if (too_long || file.held_bytes() > k_max_held_bytes) {
      failure = fmt::format("{} for {:.1f} s: stopped ({}), {} held in memory not written; {} is whole up to byte {}",
                            refused_why, std::chrono::duration<double>(now - *refused_since).count(),
                            too_long ? "--disk-wait " + a.disk_wait + " ran out"
                                     : "more than " + bytes_text(k_max_held_bytes) + " held",
                            bytes_text(file.held_bytes()), a.output, file.written_size());
    }
  };

  const auto t0 = clock_type::now();
  tools::rate_meter frame_rate(t0), knot_rate(t0);
  const auto tick = [&](clock_type::duration elapsed) {
    write_out(clock_type::now());
    if (failure) return false;
    session.request_stats();
    const auto now = clock_type::now();
    const double fps = frame_rate.per_second(p.frames(), now);
    const double kps = knot_rate.per_second(p.knots(), now);
    if (!a.quiet) {
      // Lag: how long the next record for this recorder has waited in the daemon (its STATS).
      const std::string lag = server.empty() ? std::string("-") : fmt::format("{:.0f}", server.get("client.lag_ms"));
      const std::string line = fmt::format(
          "{}  {:7.1f} s  {:8} frames  {:6.0f} frames/s  {:7.0f} knots/s  ratio {:5.1f}  lag {:>5} ms{}{}", state,
          p.duration_s(), p.frames(), fps, kps, p.ratio(file.size()).stored(), lag,
          p.skipped > 0 ? fmt::format("  skipped {}", p.skipped) : "",
          refused_since ? fmt::format("  DISK REFUSES WRITES {:.0f} s: {} held",
                                      std::chrono::duration<double>(now - *refused_since).count(),
                                      bytes_text(file.held_bytes()))
                        : "");
      std::fprintf(stderr, "%s%s%s", rewind, line.c_str(), tty ? "" : "\n");
    }
    return !(a.duration_s > 0 && std::chrono::duration<double>(elapsed).count() >= a.duration_s);
  };
  const auto outcome = session.run(std::move(h), k_tick, tick);
  if (!a.quiet && tty) std::fprintf(stderr, "%s", rewind);
  // The session is over (or stopped) while the disk still refuses: wait for it, as bounded.
  if (refused_since && !failure) {
    std::signal(SIGINT, on_signal_while_draining);
    std::signal(SIGTERM, on_signal_while_draining);
    while (refused_since && !failure) {
      if (g_signal_while_draining != 0) {
        failure = fmt::format("{} while the disk refused writes: {} held in memory not written; {} is whole up to "
                              "byte {}",
                              g_signal_while_draining == SIGTERM ? "SIGTERM" : "SIGINT", bytes_text(file.held_bytes()),
                              a.output, file.written_size());
        break;
      }
      std::this_thread::sleep_for(k_tick);
      write_out(clock_type::now());
    }
  }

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
  } else if (failure) {
    // No summary of success after a failure: what the file keeps, as the cut prefix it is.
    std::fprintf(stderr, "knotstream: %s keeps %s up to frame %llu%s: %s\n", a.output.c_str(),
                 back->corruption || back->discarded_bytes > 0 ? "a damaged recording" : "a whole recording",
                 static_cast<unsigned long long>(whole.frames_end),
                 whole.end ? "" : " (cut: no END; knotstream record --append continues it)",
                 summary_line(a.output, whole, back->file_size).c_str());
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
  cmd->add_option("--disk-wait", args->disk_wait,
                  "while the disk refuses writes (full), hold what arrives in memory and write it when there is room, "
                  "for this long at most (a duration with its unit), then stop with the file whole")
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", args->quiet, "no status line");
  cmd->footer(
      "Stopped before the session's END (--duration, Ctrl-C, SIGTERM), the file closes with the recorder's stop: "
      "whole, and --append continues it. A server that cannot be reached at first, or is not a knotstream server, "
      "is an error after a few attempts; a session that was running is reconnected without bound. A write the disk "
      "refuses is reported at once and tried again every 0.5 s for --disk-wait (at most 256 MB held): then "
      "exit 1, the file whole up to its last complete record, no summary of success.");
  cmd->callback([args] { run_record(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("record", setup_record);

}  // namespace
