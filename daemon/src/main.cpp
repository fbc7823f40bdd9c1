// knotstreamd: the capture-side daemon. Configuration, logging, signals and systemd here; the
// rest is server (daemon/src/server.cpp) over the pure core.
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "knotstream/daemon/auth.hpp"
#include "knotstream/daemon/config.hpp"
#include "knotstream/daemon/notify.hpp"
#include "knotstream/daemon/server.hpp"
#include "knotstream/daemon/sources.hpp"

namespace {

namespace asio = boost::asio;
using namespace knotstream;
using namespace knotstream::daemon;

// Under systemd (JOURNAL_STREAM set) the journal adds its own timestamps and reads the level from
// an sd-daemon "<N>" prefix (sd-daemon(3)); elsewhere a timestamped line.
class journal_priority_flag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    static const char* const prio[] = {"<7>", "<7>", "<6>", "<4>", "<3>", "<2>", "<6>"};
    const auto i = static_cast<std::size_t>(msg.level);
    const char* p = i < 7 ? prio[i] : "<6>";
    dest.append(p, p + 3);
  }
  [[nodiscard]] std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<journal_priority_flag>();
  }
};

std::shared_ptr<spdlog::logger> make_logger(const config& c) {
  spdlog::sink_ptr sink;
  if (c.log.file.empty()) sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  else sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(c.log.file.string(), false);
  auto log = std::make_shared<spdlog::logger>("knotstreamd", sink);
  const bool journal = std::getenv("JOURNAL_STREAM") != nullptr && c.log.file.empty();
  auto f = std::make_unique<spdlog::pattern_formatter>();
  if (journal) f->add_flag<journal_priority_flag>('*').set_pattern("%*%v");
  else f->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  log->set_formatter(std::move(f));
  log->set_level(spdlog::level::from_str(c.log.level));
  log->flush_on(spdlog::level::info);
  return log;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read the config file " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int run(int argc, char** argv) {
  CLI::App app{"knotstreamd: the knotstream capture daemon. Reads frames from a capture unit (serial or USB) "
               "or a replay of a recording, compresses every marker trajectory live with the error-bounded "
               "spline codec, spools the session to disk and serves it to recorders and viewers over TCP. "
               "Options override the config file; see docs/operations.md."};
  std::string config_path;
  app.add_option("-c,--config", config_path, "TOML config file (every key: systemd/knotstreamd.toml)");
  bool check_only = false;
  app.add_flag("--check-config", check_only, "Validate the configuration, print it, and exit");
  bool exit_when_done = false;
  app.add_flag("--exit-when-done", exit_when_done, "Exit (after END to the clients) when a replay source ends");

  // Flags override keys of the file; each is only applied when given.
  std::optional<std::string> source_kind_s, replay_path, serial_device, usb_id, error_bound, max_latency, sync_interval, batch_interval,
      listen_address, metrics_address, retention, stall_timeout, spool_dir, flush_interval, rotate_bytes, rotate_interval,
      token_file, log_level, log_file, client_queue, usb_serial;
  std::optional<double> rate_hz, device_rate_hz;
  std::optional<bool> paced, loop;
  std::optional<std::uint32_t> baud, max_clients;
  std::optional<std::uint16_t> port, metrics_port;
  app.add_option("--source", source_kind_s, "source.kind: replay, serial or usb")->check(CLI::IsMember({"replay", "serial", "usb"}));
  app.add_option("--replay", replay_path, "source.path: recording to replay (C3D, TRC or a knotstream recording .ksr); implies --source replay");
  app.add_option("--rate", rate_hz, "source.rate_hz: replay rate in Hz, resampled by a cubic spline (0 = the recording's own)");
  app.add_option("--paced", paced, "source.paced: replay in real time (true) or as fast as possible (false)");
  app.add_option("--loop", loop, "source.loop: start the replay over at its end");
  app.add_option("--device", serial_device, "source.device: serial tty of the capture unit; implies --source serial");
  app.add_option("--baud", baud, "source.baud: serial link speed");
  app.add_option("--usb-id", usb_id, "source.usb_id: VID:PID of the USB capture unit (hex); implies --source usb");
  app.add_option("--usb-serial", usb_serial, "source.usb_serial: only the USB unit with this serial number");
  app.add_option("--device-rate", device_rate_hz, "source.device_rate_hz: frame rate to set on the device, 60-1000 Hz (0 = keep)");
  app.add_option("--error-bound", error_bound, "codec.error_bound: ErrLim, e.g. 5mm or 0.5cm");
  app.add_option("--max-latency", max_latency, "codec.max_latency: e.g. 100ms");
  app.add_option("--batch-interval", batch_interval, "codec.batch_interval: a KNOTS batch this often, e.g. 10ms, or auto (default)");
  app.add_option("--sync-interval", sync_interval, "codec.sync_interval: SYNC points this often, e.g. 1s");
  app.add_option("--listen", listen_address, "listen.address: IP address to listen on (default 127.0.0.1: loopback only)");
  app.add_option("--port", port, "listen.port: TCP port (0 = any free port)");
  app.add_option("--metrics-port", metrics_port, "listen.metrics_port: Prometheus HTTP port (0 = off)");
  app.add_option("--metrics-address", metrics_address, "listen.metrics_address");
  app.add_option("--retention", retention, "delivery.retention: resume buffer in memory, e.g. 60s");
  app.add_option("--max-clients", max_clients, "delivery.max_clients");
  app.add_option("--client-queue", client_queue, "delivery.client_queue_bytes: per-client bound, e.g. 1MiB");
  app.add_option("--stall-timeout", stall_timeout, "delivery.stall_timeout: drop a client that reads nothing this long");
  app.add_option("--spool", spool_dir, "spool.directory: write the session here (\"\" = no spool)");
  app.add_option("--flush-interval", flush_interval, "spool.flush_interval, e.g. 1s");
  app.add_option("--rotate-bytes", rotate_bytes, "spool.rotate_bytes, e.g. 256MiB");
  app.add_option("--rotate-interval", rotate_interval, "spool.rotate_interval, e.g. 1h");
  app.add_option("--token-file", token_file, "auth.token_file: pre-shared token (without one only loopback clients)");
  app.add_option("--log-level", log_level, "log.level: trace, debug, info, warn, error, critical, off");
  app.add_option("--log-file", log_file, "log.file: log to this file (reopened on SIGHUP) instead of standard error");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  // The file, then the flags, as TOML text through the same validated parser: a bad flag is
  // reported with its key exactly like a bad line in the file.
  std::string text = config_path.empty() ? std::string() : read_file(config_path);
  auto cfg = parse_config(text, config_path.empty() ? "(defaults)" : config_path);
  if (!cfg) throw std::runtime_error(cfg.err().describe());
  std::map<std::string, std::string> over;  // table -> its overriding lines
  const auto q = [](const std::string& s) {
    std::string o = "\"";
    for (char ch : s) {
      if (ch == '"' || ch == '\\') o += '\\';
      o += ch;
    }
    return o + "\"";
  };
  const auto kv = [&](const char* table, const char* key, const std::string& value) {
    over[table] += std::string(key) + " = " + value + "\n";
  };
  if (replay_path && !source_kind_s) source_kind_s = "replay";
  if (serial_device && !source_kind_s) source_kind_s = "serial";
  if (usb_id && !source_kind_s) source_kind_s = "usb";
  if (source_kind_s) kv("source", "kind", q(*source_kind_s));
  if (replay_path) kv("source", "path", q(*replay_path));
  if (rate_hz) kv("source", "rate_hz", std::to_string(*rate_hz));
  if (paced) kv("source", "paced", *paced ? "true" : "false");
  if (loop) kv("source", "loop", *loop ? "true" : "false");
  if (serial_device) kv("source", "device", q(*serial_device));
  if (baud) kv("source", "baud", std::to_string(*baud));
  if (usb_id) kv("source", "usb_id", q(*usb_id));
  if (usb_serial) kv("source", "usb_serial", q(*usb_serial));
  if (device_rate_hz) kv("source", "device_rate_hz", std::to_string(*device_rate_hz));
  if (error_bound) kv("codec", "error_bound", q(*error_bound));
  if (max_latency) kv("codec", "max_latency", q(*max_latency));
  if (sync_interval) kv("codec", "sync_interval", q(*sync_interval));
  if (batch_interval) kv("codec", "batch_interval", q(*batch_interval));
  if (listen_address) kv("listen", "address", q(*listen_address));
  if (port) kv("listen", "port", std::to_string(*port));
  if (metrics_port) kv("listen", "metrics_port", std::to_string(*metrics_port));
  if (metrics_address) kv("listen", "metrics_address", q(*metrics_address));
  if (retention) kv("delivery", "retention", q(*retention));
  if (max_clients) kv("delivery", "max_clients", std::to_string(*max_clients));
  if (client_queue) kv("delivery", "client_queue_bytes", q(*client_queue));
  if (stall_timeout) kv("delivery", "stall_timeout", q(*stall_timeout));
  if (spool_dir) kv("spool", "directory", q(*spool_dir));
  if (flush_interval) kv("spool", "flush_interval", q(*flush_interval));
  if (rotate_bytes) kv("spool", "rotate_bytes", q(*rotate_bytes));
  if (rotate_interval) kv("spool", "rotate_interval", q(*rotate_interval));
  if (token_file) kv("auth", "token_file", q(*token_file));
  if (log_level) kv("log", "level", q(*log_level));
  if (log_file) kv("log", "file", q(*log_file));
  std::string flags_toml;
  for (const auto& [table, lines] : over) flags_toml += "[" + table + "]\n" + lines;
  auto merged = parse_config(flags_toml, "command line", *cfg);
  if (!merged) throw std::runtime_error(merged.err().describe());
  const config c = *merged;
  if (auto v = validate(c); !v) throw std::runtime_error(v.err().describe());

  if (check_only) {
    std::printf("configuration ok: source %s, listen %s:%u, spool %s\n",
                c.source.kind == source_kind::replay ? c.source.replay_path.c_str() : c.source.kind == source_kind::serial ? c.source.serial_device.c_str() : "usb",
                c.listen.address.c_str(), c.listen.port, c.spool.directory.empty() ? "off" : c.spool.directory.c_str());
    return 0;
  }

  auto log = make_logger(c);
  std::vector<std::uint8_t> token;
  if (!c.auth.token_file.empty()) token = read_token_file(c.auth.token_file);
  if (token.empty() && c.listen.address != "127.0.0.1" && c.listen.address != "::1") {
    log->warn("listening on {} without auth.token_file: only loopback clients will be accepted", c.listen.address);
  }

  const std::unique_ptr<drivers::frame_source> source = make_source(c.source);

  asio::io_context io(1);
  server srv(io, c, std::move(token), log);
  srv.start();
  notifier notify;
  srv.attach(*source);
  source->start(srv.sink());
  log->info("source: {}", source->describe());
  for (const auto& w : source->warnings()) log->warn("source: {}", w);
  notify.send("READY=1\nSTATUS=" + srv.status_line());

  int exit_code = 0;
  bool stopping = false;
  const auto stop = [&](const char* why) {
    if (stopping) return;
    stopping = true;
    log->info("{}: finishing the session", why);
    notify.send("STOPPING=1\nSTATUS=stopping");
    // The server stops taking frames first: an unpaced replay held back by the sink lets go, so
    // the join below (on this loop's thread) cannot wait for the loop.
    srv.shutdown([&] { io.stop(); });
    source->stop();
  };
  if (exit_when_done) srv.on_source_finished([&] { stop("the source ended"); });

  asio::signal_set signals(io, SIGTERM, SIGINT, SIGHUP);
  std::function<void(const boost::system::error_code&, int)> on_signal = [&](const boost::system::error_code& ec, int sig) {
    if (ec) return;
    if (sig == SIGHUP) {
      // Reopen the log file (logrotate); spdlog's file sink reopens by being replaced.
      if (!c.log.file.empty()) {
        auto fresh = make_logger(c);
        log->sinks() = fresh->sinks();
      }
      log->info("SIGHUP: logs reopened");
      signals.async_wait(on_signal);
      return;
    }
    stop(sig == SIGTERM ? "SIGTERM" : "SIGINT");
  };
  signals.async_wait(on_signal);

  // Watchdog and STATUS= from a timer on the loop: a ping proves the loop runs.
  asio::steady_timer pet(io);
  const auto interval = notify.watchdog_interval() ? *notify.watchdog_interval() / 2 : std::chrono::microseconds(5'000'000);
  std::string last_status;
  std::function<void(const boost::system::error_code&)> on_pet = [&](const boost::system::error_code& ec) {
    if (ec || stopping) return;
    std::string msg;
    if (notify.watchdog_interval()) msg = "WATCHDOG=1\n";
    const auto status = srv.status_line();
    if (status != last_status) msg += "STATUS=" + status;
    last_status = status;
    if (!msg.empty() && !notify.send(msg) && notify.dropped() == 1) {
      log->warn("the service manager does not read its notification socket ($NOTIFY_SOCKET): messages are dropped");
    }
    pet.expires_after(interval);
    pet.async_wait(on_pet);
  };
  pet.expires_after(std::chrono::milliseconds(1));
  pet.async_wait(on_pet);

  io.run();
  source->stop();
  log->info("knotstreamd stopped");
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "knotstreamd: error: %s\n", e.what());
    return 1;
  }
}
