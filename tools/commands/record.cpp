// `knotstream record HOST:PORT -o FILE`: the remote recorder. Subscribes as `record`, writes every
// session record to a recording file, reconnects with backoff and resumes, so an interrupted
// recording is identical to an uninterrupted one. A live status line on stderr, a summary at the end.
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <string>

#include "command.hpp"
#include "knotstream/client/connection.hpp"
#include "knotstream/client/recording_file.hpp"

namespace knotstream::tools {

/// "host:port" (also "[v6]:port") into its parts; throws command_error. Shared with tail/stats.
std::pair<std::string, std::uint16_t> parse_endpoint(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 >= text.size()) {
    throw command_error("'" + text + "' is not HOST:PORT (e.g. 127.0.0.1:7455)", 2);
  }
  std::string host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty()) host = "127.0.0.1";
  int port = 0;
  try {
    port = std::stoi(text.substr(colon + 1));
  } catch (const std::exception&) {
    port = -1;
  }
  if (port <= 0 || port > 65535) throw command_error("'" + text + "': the port must be 1-65535", 2);
  return {host, static_cast<std::uint16_t>(port)};
}

/// The token of a token file, without a trailing newline; throws command_error.
std::string read_token(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw command_error("cannot read the token file " + path);
  std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  if (t.empty()) throw command_error("the token file " + path + " is empty");
  return t;
}

}  // namespace knotstream::tools

namespace {

using namespace knotstream;
using clock_type = std::chrono::steady_clock;

struct record_args {
  std::string endpoint;
  std::string output;
  std::string token_file;
  std::string name = "knotstream-record";
  bool append = false;
  bool quiet = false;
  double duration_s = 0;
};

struct progress {
  double rate_hz = 0;
  std::uint64_t first_frame = 0;
  std::uint64_t frames_end = 0;  // KNOTS frame_end of the newest batch
  std::uint64_t records = 0;
  std::uint64_t knots_records = 0;
  std::uint64_t skipped = 0;
  std::uint64_t dropped_frames = 0;
  std::uint64_t gaps = 0;
  std::map<std::string, double> server;  // the newest STATS
  std::optional<protocol::end> end;
  bool have_descriptor = false;
};

std::string status_line(const progress& p, clock_type::time_point t0, const std::string& state) {
  const double wall = std::chrono::duration<double>(clock_type::now() - t0).count();
  const double frames = double(p.frames_end - std::min(p.frames_end, p.first_frame));
  const double duration = p.rate_hz > 0 ? frames / p.rate_hz : 0;
  const auto get = [&](const char* k) {
    auto it = p.server.find(k);
    return it == p.server.end() ? 0.0 : it->second;
  };
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s  %7.1f s captured  %8.0f frames  %6.0f frames/s  %6.0f knots/s  ratio %5.1f  lag %5.0f ms%s",
                state.c_str(), duration, frames, wall > 0 ? frames / wall : 0.0,
                wall > 0 ? get("knots_out") / std::max(wall, 1e-3) : 0.0, get("compression_ratio"), get("client.lag_ms"),
                p.skipped > 0 ? ("  SKIPPED " + std::to_string(p.skipped)).c_str() : "");
  return buf;
}

void run_record(const record_args& a) {
  const auto [host, port] = tools::parse_endpoint(a.endpoint);
  client::recording_file_writer file;
  client::client_options o;
  o.host = host;
  o.port = port;
  o.client_name = a.name;
  o.client_role = protocol::role::recorder;
  o.delivery_class = protocol::delivery::record;
  if (!a.token_file.empty()) o.token = tools::read_token(a.token_file);
  if (a.append && std::filesystem::exists(a.output)) {
    auto state = file.open_append(a.output);
    if (!state) throw tools::command_error(a.output + ": " + state.err().describe());
    if (state->last_seq()) o.resume_state = *state;
  } else {
    auto r = file.create(a.output);
    if (!r) throw tools::command_error(a.output + ": " + r.err().describe());
  }

  boost::asio::io_context io;
  progress p;
  std::string state = "connecting";
  std::optional<std::string> failure;
  const auto t0 = clock_type::now();
  client::client_handler h;
  std::unique_ptr<client::connection> conn;
  h.on_record = [&](const protocol::record& r) {
    const auto& m = r.body;
    if (const auto* s = std::get_if<protocol::stats>(&m)) {
      for (const auto& e : s->entries) p.server[e.name] = e.value;
      return;
    }
    const bool session = protocol::session_seq(m).has_value();
    if (!session && !std::holds_alternative<protocol::skip>(m)) return;
    if (auto w = file.append(m, r.flags); !w) {
      failure = "writing " + a.output + ": " + w.err().describe();
      conn->stop();
      return;
    }
    ++p.records;
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      p.rate_hz = d->rate_hz;
      if (!p.have_descriptor) p.first_frame = d->first_frame;
      p.have_descriptor = true;
    } else if (const auto* k = std::get_if<protocol::knots>(&m)) {
      ++p.knots_records;
      p.frames_end = k->frame_end;
    } else if (const auto* s = std::get_if<protocol::skip>(&m)) {
      if (s->reason != protocol::skip_reason::late_join) p.skipped += s->seq_end - s->seq_begin;
    } else if (const auto* d = std::get_if<protocol::drop>(&m)) {
      p.dropped_frames += d->frame_end - d->frame_begin;
    } else if (std::holds_alternative<protocol::gap>(m)) {
      ++p.gaps;
    } else if (const auto* e = std::get_if<protocol::end>(&m)) {
      p.end = *e;
    }
  };
  h.on_state = [&](client::connection_state s, const std::string& why) {
    state = client::to_string(s);
    if (!a.quiet) std::fprintf(stderr, "\r\033[K%s: %s\n", client::to_string(s), why.c_str());
    if (s == client::connection_state::stopped) {
      if (!p.end && why != "stopped" && why != "session ended") failure = why;
      io.stop();
    }
  };
  conn = std::make_unique<client::connection>(io.get_executor(), o, h);

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) conn->stop();
  });
  boost::asio::steady_timer tick(io);
  std::function<void(const boost::system::error_code&)> on_tick = [&](const boost::system::error_code& ec) {
    if (ec) return;
    (void)file.flush();
    conn->request_stats();
    if (!a.quiet) std::fprintf(stderr, "\r\033[K%s", status_line(p, t0, state).c_str());
    if (a.duration_s > 0 && std::chrono::duration<double>(clock_type::now() - t0).count() >= a.duration_s) {
      conn->stop();
      return;
    }
    tick.expires_after(std::chrono::milliseconds(500));
    tick.async_wait(on_tick);
  };
  tick.expires_after(std::chrono::milliseconds(500));
  tick.async_wait(on_tick);
  conn->start();
  io.run();
  conn->stop();
  conn.reset();
  if (auto r = file.close(); !r && !failure) failure = "closing " + a.output + ": " + r.err().describe();

  const auto c = p;  // the summary
  const double frames = double(c.frames_end - std::min(c.frames_end, c.first_frame));
  std::printf("%s: %llu records, %.0f frames (%.1f s at %.1f Hz), %llu KNOTS, %llu gaps, %llu device frames dropped, "
              "%llu records skipped, %llu bytes\n",
              a.output.c_str(), static_cast<unsigned long long>(c.records), frames, c.rate_hz > 0 ? frames / c.rate_hz : 0.0,
              c.rate_hz, static_cast<unsigned long long>(c.knots_records), static_cast<unsigned long long>(c.gaps),
              static_cast<unsigned long long>(c.dropped_frames), static_cast<unsigned long long>(c.skipped),
              static_cast<unsigned long long>(std::filesystem::exists(a.output) ? std::filesystem::file_size(a.output) : 0));
  if (c.end) {
    std::printf("session ended (%s): %llu frames in, %llu dropped, %llu KNOTS, %llu payload bytes\n",
                c.end->reason == protocol::end_reason::shutdown ? "server shutdown"
                : c.end->reason == protocol::end_reason::source_ended ? "source ended" : "error",
                static_cast<unsigned long long>(c.end->frames_in), static_cast<unsigned long long>(c.end->frames_dropped),
                static_cast<unsigned long long>(c.end->knot_records), static_cast<unsigned long long>(c.end->payload_bytes));
  }
  if (failure) throw tools::command_error(*failure);
}

void setup_record(CLI::App& app) {
  auto args = std::make_shared<record_args>();
  auto* cmd = app.add_subcommand("record", "Record a knotstreamd session to a file (lossless; reconnects and resumes)");
  cmd->add_option("endpoint", args->endpoint, "knotstreamd address, HOST:PORT")->required();
  cmd->add_option("-o,--output", args->output, "recording file to write")->required();
  cmd->add_option("--token-file", args->token_file, "pre-shared token (the server's auth.token_file)");
  cmd->add_option("--name", args->name, "client name shown in the daemon's logs");
  cmd->add_flag("--append", args->append, "continue an existing recording (resumes after its last record)");
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0 = until the session ends)");
  cmd->add_flag("-q,--quiet", args->quiet, "no status line");
  cmd->callback([args] { run_record(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("record", setup_record);

}  // namespace
