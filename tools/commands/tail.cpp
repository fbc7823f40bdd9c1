// `knotstream tail HOST:PORT`: a live view of a knotstreamd session in the terminal: per-marker
// last reconstructed position, knots/s, compression ratio, latency.
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <optional>

#include "command.hpp"
#include "knotstream/client/connection.hpp"
#include "knotstream/codec/stream_decoder.hpp"

namespace knotstream::tools {
std::pair<std::string, std::uint16_t> parse_endpoint(const std::string& text);  // record.cpp
std::string read_token(const std::string& path);                                // record.cpp
}  // namespace knotstream::tools

namespace {

using namespace knotstream;
using clock_type = std::chrono::steady_clock;

struct tail_args {
  std::string endpoint;
  std::string token_file;
  std::vector<std::string> channels;
  int updates = 0;  // 0 = until interrupted or the session ends
  bool plain = false;
};

void run_tail(const tail_args& a) {
  const auto [host, port] = tools::parse_endpoint(a.endpoint);
  client::client_options o;
  o.host = host;
  o.port = port;
  o.client_name = "knotstream-tail";
  o.client_role = protocol::role::viewer;
  o.delivery_class = protocol::delivery::live;
  o.channels = a.channels;
  if (!a.token_file.empty()) o.token = tools::read_token(a.token_file);

  boost::asio::io_context io;
  std::optional<codec::stream_decoder> dec;
  std::vector<std::string> labels;
  std::uint64_t first_frame = 0;
  double rate = 0;
  bool synced = false;
  std::uint64_t skips = 0, batches = 0;
  std::map<std::string, double> server;
  std::string state = "connecting", failure;
  bool ended = false;
  client::client_handler h;
  std::unique_ptr<client::connection> conn;
  h.on_record = [&](const protocol::record& r) {
    const auto& m = r.body;
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      auto c = codec::stream_decoder::create(d->codec_descriptor);
      if (!c) {
        failure = "descriptor: " + c.err().message;
        conn->stop();
        return;
      }
      dec.emplace(std::move(*c));
      labels = d->labels;
      first_frame = d->first_frame;
      rate = d->rate_hz;
      synced = false;
    } else if (const auto* s = std::get_if<protocol::sync>(&m)) {
      if (dec) synced = dec->apply_sync(s->state).ok();
    } else if (const auto* k = std::get_if<protocol::knots>(&m)) {
      if (dec && synced) {
        synced = dec->decode_batch(k->payload).ok();
        ++batches;
        dec->discard_before(dec->decoded_through() - static_cast<std::int64_t>(rate * 2));
      }
    } else if (std::holds_alternative<protocol::skip>(m)) {
      ++skips;
      synced = false;  // wait for the SYNC the skip leads to
    } else if (const auto* st = std::get_if<protocol::stats>(&m)) {
      for (const auto& e : st->entries) server[e.name] = e.value;
    } else if (std::holds_alternative<protocol::end>(m)) {
      ended = true;
    }
  };
  h.on_state = [&](client::connection_state s, const std::string& why) {
    state = client::to_string(s) + std::string(" (") + why + ")";
    if (s == client::connection_state::stopped) io.stop();
  };
  conn = std::make_unique<client::connection>(io.get_executor(), o, h);
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) conn->stop();
  });

  const auto t0 = clock_type::now();
  int shown = 0;
  std::uint64_t last_batches = 0;
  auto last_t = t0;
  boost::asio::steady_timer tick(io);
  std::function<void(const boost::system::error_code&)> on_tick = [&](const boost::system::error_code& ec) {
    if (ec) return;
    conn->request_stats();
    const auto now = clock_type::now();
    const double dt = std::chrono::duration<double>(now - last_t).count();
    const double batches_per_s = dt > 0 ? double(batches - last_batches) / dt : 0;
    last_batches = batches;
    last_t = now;
    const auto get = [&](const char* k) {
      auto it = server.find(k);
      return it == server.end() ? 0.0 : it->second;
    };
    std::string out;
    if (!a.plain) out += "\033[H\033[2J";
    char line[256];
    const std::int64_t through = dec ? dec->decoded_through() : -1;
    std::snprintf(line, sizeof line, "%s  frame %lld  %.0f Hz  KNOTS/s %.1f  knots out %.0f  ratio %.1f  latency %.0f ms  skips %llu\n",
                  a.endpoint.c_str(), static_cast<long long>(through < 0 ? 0 : first_frame + static_cast<std::uint64_t>(through)),
                  rate, batches_per_s, get("knots_out"), get("compression_ratio"), get("client.latency_ms"),
                  static_cast<unsigned long long>(skips));
    out += line;
    out += "  " + state + "\n";
    for (std::size_t m = 0; m < labels.size(); ++m) {
      std::optional<vec3> p;
      if (dec) {
        const auto c = dec->covered_through(m);
        if (c >= 0) p = dec->sample(m, c);
      }
      if (p) std::snprintf(line, sizeof line, "  %-16s %10.1f %10.1f %10.1f mm\n", labels[m].c_str(), p->x, p->y, p->z);
      else std::snprintf(line, sizeof line, "  %-16s %10s\n", labels[m].c_str(), "-");
      out += line;
    }
    std::fputs(out.c_str(), stdout);
    std::fflush(stdout);
    if ((a.updates > 0 && ++shown >= a.updates) || ended) {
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
  if (!failure.empty()) throw tools::command_error(failure);
}

void setup_tail(CLI::App& app) {
  auto args = std::make_shared<tail_args>();
  auto* cmd = app.add_subcommand("tail", "Live view of a knotstreamd session: last position of each marker, rates, ratio, latency");
  cmd->add_option("endpoint", args->endpoint, "knotstreamd address, HOST:PORT")->required();
  cmd->add_option("--token-file", args->token_file, "pre-shared token (the server's auth.token_file)");
  cmd->add_option("--channels", args->channels, "labels or globs to show (default: all)");
  cmd->add_option("--updates", args->updates, "stop after this many screen updates (0 = until Ctrl-C or the end)");
  cmd->add_flag("--plain", args->plain, "no terminal control codes (for logs and pipes)");
  cmd->callback([args] { run_tail(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("tail", setup_tail);

}  // namespace
