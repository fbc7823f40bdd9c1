// `knotstream record HOST:PORT -o FILE`: the remote recorder. Subscribes as `record`, writes every
// session record to a recording file, reconnects with backoff and resumes, so an interrupted
// recording is identical to an uninterrupted one. A live status line on stderr, a summary at the end.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "client_session.hpp"
#include "command.hpp"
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
  bool quiet = false;
  double duration_s = 0;
};

// What the recording holds so far. Every session record written goes through account(); with
// --append the records already in the file do too, so the figures describe the whole file.
struct progress {
  double rate_hz = 0;
  std::size_t markers = 0;
  std::uint64_t first_frame = 0;
  std::uint64_t frames_end = 0;  // KNOTS frame_end of the newest batch
  std::uint64_t records = 0;
  std::uint64_t knot_records = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t skipped = 0;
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

  void account(const protocol::record& r) {
    const auto& m = r.body;
    ++records;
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
      if (s->reason != protocol::skip_reason::late_join) skipped += s->seq_end - s->seq_begin;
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

void run_record(const record_args& a) {
  auto o = tools::make_client_options(a.server, a.name, protocol::role::recorder, protocol::delivery::record);
  client::recording_file_writer file;
  progress p;
  if (a.append && std::filesystem::exists(a.output)) {
    // Account for what the file holds; open_append then cuts off a partial tail, if any.
    auto read = client::read_recording_file(a.output, [&](const protocol::record& r) {
      if (protocol::session_seq(r.body) || std::holds_alternative<protocol::skip>(r.body)) p.account(r);
    });
    if (!read) throw tools::command_error(a.output + ": " + read.err().describe());
    if (p.end) {
      // The session is over and the file has its END: there is nothing left to receive.
      std::printf("%s: already complete (the session's END is in the file); nothing to append\n", a.output.c_str());
      return;
    }
    auto state = file.open_append(a.output);
    if (!state) throw tools::command_error(a.output + ": " + state.err().describe());
    if (state->last_seq()) o.resume_state = *state;
  } else {
    auto r = file.create(a.output);
    if (!r) throw tools::command_error(a.output + ": " + r.err().describe());
  }

  tools::client_session session(o);
  tools::server_counters server;
  std::string state = "connecting";
  std::optional<std::string> failure;
  client::client_handler h;
  h.on_record = [&](const protocol::record& r) {
    if (server.update(r)) return;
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
    if (auto f = file.flush(); !f && !failure) failure = "writing " + a.output + ": " + f.err().describe();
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
          p.skipped > 0 ? fmt::format("  SKIPPED {}", p.skipped) : "");
      std::fprintf(stderr, "%s%s%s", rewind, line.c_str(), tty ? "" : "\n");
    }
    return !(a.duration_s > 0 && std::chrono::duration<double>(elapsed).count() >= a.duration_s);
  };
  const auto outcome = session.run(std::move(h), std::chrono::milliseconds(500), tick);
  if (!a.quiet && tty) std::fprintf(stderr, "%s", rewind);
  if (outcome.failed() && !failure) failure = outcome.reason;
  if (auto r = file.close(); !r && !failure) failure = "closing " + a.output + ": " + r.err().describe();

  std::printf("%s\n", fmt::format("{}: {} records, {} frames x {} markers ({:.1f} s at {:.1f} Hz), {} knots in {} KNOTS "
                                  "records, {} gaps, {} device frames dropped, {} records skipped, {} bytes: ratio {}",
                                  a.output, p.records, p.frames(), p.markers, p.duration_s(), p.rate_hz, p.knots(),
                                  p.knot_records, p.gaps, p.dropped_frames, p.skipped, file.size(),
                                  session::describe(p.ratio(file.size())))
                          .c_str());
  if (p.end) {
    std::printf("%s\n", fmt::format("session ended ({}): {} frames in, {} dropped, {} KNOTS records, {} payload bytes",
                                    tools::to_text(p.end->reason), p.end->frames_in, p.end->frames_dropped,
                                    p.end->knot_records, p.end->payload_bytes)
                            .c_str());
  }
  if (p.decode_error) {
    std::fprintf(stderr, "knotstream: warning: %s: the codec refused a record (%s); the file holds it as received\n",
                 a.output.c_str(), p.decode_error->describe().c_str());
  }
  if (failure) throw tools::command_error(*failure);
}

void setup_record(CLI::App& app) {
  auto args = std::make_shared<record_args>();
  auto* cmd = app.add_subcommand("record", "Record a knotstreamd session to a file (lossless; reconnects and resumes)");
  tools::add_server_options(cmd, args->server);
  cmd->add_option("-o,--output", args->output, "recording file to write")->required();
  cmd->add_option("--name", args->name, "client name shown in the daemon's logs");
  cmd->add_flag("--append", args->append, "continue an existing recording (resumes after its last record)");
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0 = until the session ends)");
  cmd->add_flag("-q,--quiet", args->quiet, "no status line");
  cmd->callback([args] { run_record(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("record", setup_record);

}  // namespace
