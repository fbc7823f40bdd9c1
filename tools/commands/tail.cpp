// `knotstream tail HOST:PORT`: a live view of a knotstreamd session in the terminal: per-marker
// reconstructed position (the decoded sample of the newest final frame, or since when the marker is
// hidden), knots/s, the ratio of what it received, latency. Only the channels asked for are shown
// (the server may send them all), in as many rows as the terminal has.
#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "client_session.hpp"
#include "command.hpp"
#include "knotstream/protocol/channel_pattern.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "knotstream/session/sample_decoder.hpp"

namespace {

using namespace knotstream;
using clock_type = std::chrono::steady_clock;

struct tail_args {
  tools::server_args server;
  std::vector<std::string> channels;
  int updates = 0;         // 0 = no bound
  double duration_s = 0;   // 0 = no bound
  bool plain = false;
  int rows = 0;            // 0 = the terminal's height (every marker in --plain or a pipe)
};

// The newest reconstructed position of a marker.
struct last_seen {
  vec3 position_mm;
  std::uint64_t frame = 0;
};

// Lines a screen update may take: --rows, else the terminal's height; 0 = no bound.
std::size_t screen_rows(const tail_args& a) {
  if (a.rows > 0) return std::size_t(a.rows);
  if (a.plain || ::isatty(::fileno(stdout)) == 0) return 0;
  winsize w{};
  if (::ioctl(::fileno(stdout), TIOCGWINSZ, &w) != 0 || w.ws_row == 0) return 0;
  return w.ws_row;
}

void run_tail(const tail_args& a) {
  auto o = tools::make_client_options(a.server, "knotstream-tail", protocol::role::viewer, protocol::delivery::live);
  o.channels = a.channels;
  tools::client_session session(o);
  tools::server_counters server;
  session::sample_decoder decoder;
  std::vector<session::decoded_frame> frames;
  std::vector<std::string> labels;
  std::vector<std::string> units;  // per channel: "mm" for markers, a model output's own unit
  std::vector<std::optional<last_seen>> last;
  std::vector<std::size_t> shown_channels;  // the channels asked for, in the descriptor's order
  std::optional<std::uint64_t> first_frame, newest_frame;
  double rate_hz = 0;
  std::uint64_t skips = 0;
  std::uint64_t payload_bytes = 0;
  std::string state = "connecting";

  client::client_handler h;
  h.on_record = [&](const protocol::record& r) {
    if (server.update(r)) return;
    const auto& m = r.body;
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      labels = d->labels;
      units.assign(labels.size(), "mm");
      for (std::size_t c = 0; c < d->channels.size() && c < units.size(); ++c) units[c] = d->channels[c].unit;
      last.assign(labels.size(), std::nullopt);
      rate_hz = d->rate_hz;
      shown_channels.clear();
      for (std::size_t c = 0; c < labels.size(); ++c) {
        if (a.channels.empty() || protocol::any_label_matches(a.channels, {labels[c]})) shown_channels.push_back(c);
      }
    } else if (std::holds_alternative<protocol::skip>(m)) {
      ++skips;
    }
    frames.clear();
    if (auto ok = decoder.on_record(r, frames); !ok) {
      // The decoder waits for the next SYNC; a live view goes on.
      std::fprintf(stderr, "knotstream: warning: %s\n", ok.err().describe().c_str());
    }
    if (const auto* k = std::get_if<protocol::knots>(&m)) payload_bytes += k->payload.size();
    for (const auto& f : frames) {
      if (!first_frame) first_frame = f.frame;
      newest_frame = f.frame;
      for (std::size_t c = 0; c < last.size() && c < f.valid.size(); ++c) {
        if (f.valid[c]) last[c] = last_seen{f.positions_mm[c], f.frame};
      }
    }
  };
  h.on_state = [&](client::connection_state s, const std::string& why) {
    state = client::to_string(s) + (why.empty() ? std::string() : " (" + why + ")");
  };

  const auto t0 = clock_type::now();
  tools::rate_meter knot_rate(t0);
  int shown = 0;
  const auto tick = [&](clock_type::duration elapsed) {
    session.request_stats();
    const double kps = knot_rate.per_second(decoder.stats().knots, clock_type::now());
    std::string out = a.plain ? "" : "\033[H\033[2J";
    // What this view received (its channels, since it joined) against the bytes it was sent.
    const std::uint64_t span = newest_frame ? *newest_frame + 1 - *first_frame : 0;
    const auto ratio = session::measure_ratio(span, labels.size(), session.bytes_received(), payload_bytes);
    out += fmt::format("{}  frame {}  {:.0f} Hz  {:.0f} knots/s  ratio {} as received  latency {:.0f} ms  skips {}\n",
                       a.server.endpoint, newest_frame ? std::to_string(*newest_frame) : std::string("-"), rate_hz, kps,
                       session::describe(ratio), server.get("client.latency_ms"), skips);
    out += "  " + state + "\n";
    std::size_t width = 5;
    for (const auto c : shown_channels) width = std::max(width, labels[c].size());
    // Two header lines, then markers; the last row says how many did not fit.
    const std::size_t rows = screen_rows(a);
    std::size_t room = shown_channels.size();
    if (rows > 0 && 2 + room > rows) room = rows > 3 ? rows - 3 : 0;
    for (std::size_t i = 0; i < room; ++i) {
      const auto m = shown_channels[i];
      if (!last[m]) {
        out += fmt::format("  {:<{}} {:>10}  not seen since the view joined\n", labels[m], width, "-");
      } else if (newest_frame && last[m]->frame < *newest_frame) {
        // Not in the newest frame: where it was last is not where it is.
        const std::uint64_t since = last[m]->frame + 1;
        out += fmt::format("  {:<{}} {:>10}  hidden since frame {} ({:.1f} s)\n", labels[m], width, "-", since,
                           rate_hz > 0 ? double(*newest_frame + 1 - since) / rate_hz : 0.0);
      } else {
        const auto& p = last[m]->position_mm;
        out += fmt::format("  {:<{}} {:10.1f} {:10.1f} {:10.1f} {}  (frame {})\n", labels[m], width, p.x, p.y, p.z,
                           units[m], last[m]->frame);
      }
    }
    if (room < shown_channels.size()) {
      out += fmt::format("  ... {} more of {} markers (--channels to choose, e.g. --channels 'L*')\n",
                         shown_channels.size() - room, shown_channels.size());
    }
    std::fputs(out.c_str(), stdout);
    std::fflush(stdout);
    ++shown;
    if (a.updates > 0 && shown >= a.updates) return false;
    if (a.duration_s > 0 && std::chrono::duration<double>(elapsed).count() >= a.duration_s) return false;
    return true;
  };
  const auto outcome = session.run(std::move(h), std::chrono::milliseconds(500), tick);
  if (!outcome.connected) {
    // Bounded by --updates or --duration, or interrupted, before any knotstream server answered.
    const std::string why = outcome.last_problem.empty() ? outcome.reason : outcome.last_problem;
    throw tools::command_error(a.server.endpoint + ": not connected: " + why, exit_code::peer_failure);
  }
  if (outcome.failed()) throw tools::command_error(a.server.endpoint + ": " + outcome.reason, exit_code::peer_failure);
  if (outcome.end_received) std::printf("%s: the session ended\n", a.server.endpoint.c_str());
}

void setup_tail(CLI::App& app) {
  auto args = std::make_shared<tail_args>();
  auto* cmd = app.add_subcommand("tail", "Live view of a knotstreamd session: last position of each marker, knots/s, ratio, latency");
  tools::add_server_options(cmd, args->server);
  cmd->add_option("--channels", args->channels, "labels or globs to show (default: all)");
  cmd->add_option("--updates", args->updates, "stop after this many screen updates, 2 a second (0 = no limit)");
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0 = no limit)");
  cmd->add_flag("--plain", args->plain, "no terminal control codes (for logs and pipes)");
  cmd->add_option("--rows", args->rows, "lines per update (default: the terminal's height; all markers with --plain)")
      ->check(CLI::Range(4, 100000));
  cmd->footer("Runs until Ctrl-C, the end of the session, or the --updates/--duration bound.");
  cmd->callback([args] { run_tail(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("tail", setup_tail);

}  // namespace
