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

#include <array>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <variant>
#include <vector>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/daemon/auth.hpp"
#include "knotstream/daemon/config.hpp"
#include "knotstream/daemon/config_files.hpp"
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

// A start-up failure with its exit status (knotstream/core/exit_code.hpp).
class startup_error : public std::runtime_error {
 public:
  startup_error(const std::string& message, exit_code code) : std::runtime_error(message), code_(code) {}
  [[nodiscard]] exit_code code() const noexcept { return code_; }

 private:
  exit_code code_;
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw startup_error("cannot read the config file " + path, exit_code::no_input);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// What the command line says: the config file, the two mode flags, and the keys it overrides.
struct command_line {
  std::string config_path;
  bool check_only = false;
  bool exit_when_done = false;
  std::vector<key_override> overrides;
};

// One flag per config key (config_keys()), typed as the key's value so CLI11 rejects "--port x".
// Returns the parsed command line, or the exit code when CLI11 has answered (--help, an error).
std::variant<command_line, int> parse_command_line(int argc, char** argv) {
  CLI::App app{"knotstreamd: the knotstream capture daemon. Reads frames from a capture unit (serial or USB) "
               "or a replay of a recording, compresses every marker trajectory live with the error-bounded "
               "spline codec, spools the session to disk and serves it to recorders and viewers over TCP. "
               "Options override the config file; see docs/operations.md."};
  app.set_version_flag("--version", std::string("knotstreamd ") + KNOTSTREAM_VERSION);
  app.footer(exit_codes_help());
  command_line cl;
  app.add_option("-c,--config", cl.config_path, "TOML config file (every key: systemd/knotstreamd.toml)");
  app.add_flag("--check-config", cl.check_only, "Validate the configuration and every file it names (replay, token, spool, log), print it, and exit");
  app.add_flag("--exit-when-done", cl.exit_when_done, "Exit (after END to the clients) when a replay source ends");
  using slot = std::variant<std::optional<std::string>, std::optional<bool>, std::optional<std::int64_t>, std::optional<double>>;
  const auto keys = config_keys();
  std::vector<slot> slots(keys.size());  // sized once: CLI11 keeps pointers into it
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto& k = keys[i];
    const std::string name(k.flag), help = std::string(k.key) + ": " + std::string(k.help);
    switch (k.value) {
      case flag_value::text: app.add_option(name, slots[i].emplace<std::optional<std::string>>(), help); break;
      case flag_value::boolean: app.add_option(name, slots[i].emplace<std::optional<bool>>(), help); break;
      case flag_value::integer: app.add_option(name, slots[i].emplace<std::optional<std::int64_t>>(), help); break;
      case flag_value::real: app.add_option(name, slots[i].emplace<std::optional<double>>(), help); break;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version answer 0; every command-line error is exit_code::usage.
    return app.exit(e) == 0 ? to_int(exit_code::ok) : to_int(exit_code::usage);
  }
  for (std::size_t i = 0; i < keys.size(); ++i) {
    std::optional<std::string> text = std::visit(
        [](const auto& v) -> std::optional<std::string> {
          if (!v) return std::nullopt;
          using T = std::decay_t<decltype(*v)>;
          if constexpr (std::is_same_v<T, std::string>) return *v;
          else if constexpr (std::is_same_v<T, bool>) return *v ? "true" : "false";
          else if constexpr (std::is_same_v<T, std::int64_t>) return std::to_string(*v);
          else {
            std::array<char, 64> buf{};
            const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), *v);
            return std::string(buf.data(), r.ptr);
          }
        },
        slots[i]);
    if (text) cl.overrides.push_back({std::string(keys[i].key), std::move(*text)});
  }
  return cl;
}

// The file, then the flags through the same validated parser, then the cross-field rules.
// Throws startup_error (exit_code::usage) naming the key of a bad value.
config load_config(const command_line& cl) {
  const std::string text = cl.config_path.empty() ? std::string() : read_file(cl.config_path);
  auto cfg = parse_config(text, cl.config_path.empty() ? "(defaults)" : cl.config_path);
  if (!cfg) throw startup_error(cfg.err().describe(), exit_code::usage);
  auto merged = apply_overrides(*cfg, cl.overrides);
  if (!merged) throw startup_error(merged.err().describe(), exit_code::usage);
  if (auto v = validate(*merged); !v) throw startup_error(v.err().describe(), exit_code::usage);
  return *merged;
}

void print_config(const config& c) {
  std::printf("configuration ok: source %s, listen %s:%u, spool %s\n",
              c.source.kind == source_kind::replay ? c.source.replay_path.c_str() : c.source.kind == source_kind::serial ? c.source.serial_device.c_str() : "usb",
              c.listen.address.c_str(), c.listen.port, c.spool.directory.empty() ? "off" : c.spool.directory.c_str());
}

// SIGTERM/SIGINT stop; SIGHUP reopens the log file (logrotate). Lives as long as the loop runs.
class signal_handler {
 public:
  signal_handler(asio::io_context& io, const config& c, std::shared_ptr<spdlog::logger> log, std::function<void(const char*)> stop)
      : signals_(io, SIGTERM, SIGINT, SIGHUP), cfg_(c), log_(std::move(log)), stop_(std::move(stop)) {
    wait();
  }

 private:
  void wait() {
    signals_.async_wait([this](const boost::system::error_code& ec, int sig) {
      if (ec) return;
      if (sig != SIGHUP) {
        stop_(sig == SIGTERM ? "SIGTERM" : "SIGINT");
        return;
      }
      // spdlog's file sink reopens by being replaced.
      if (!cfg_.log.file.empty()) log_->sinks() = make_logger(cfg_)->sinks();
      log_->info("SIGHUP: logs reopened");
      wait();
    });
  }
  asio::signal_set signals_;
  const config& cfg_;
  std::shared_ptr<spdlog::logger> log_;
  std::function<void(const char*)> stop_;
};

// Watchdog pings and STATUS= from a timer on the loop: a ping proves the loop runs.
class watchdog {
 public:
  watchdog(asio::io_context& io, notifier& n, const server& srv, spdlog::logger& log, const bool& stopping)
      : timer_(io), notify_(n), srv_(srv), log_(log), stopping_(stopping),
        interval_(n.watchdog_interval() ? *n.watchdog_interval() / 2 : std::chrono::microseconds(5'000'000)) {
    timer_.expires_after(std::chrono::milliseconds(1));
    wait();
  }

 private:
  void wait() {
    timer_.async_wait([this](const boost::system::error_code& ec) {
      if (ec || stopping_) return;
      std::string msg;
      if (notify_.watchdog_interval()) msg = "WATCHDOG=1\n";
      const auto status = srv_.status_line();
      if (status != last_status_) msg += "STATUS=" + status;
      last_status_ = status;
      if (!msg.empty() && !notify_.send(msg) && notify_.dropped() == 1) {
        log_.warn("the service manager does not read its notification socket ($NOTIFY_SOCKET): messages are dropped");
      }
      timer_.expires_after(interval_);
      wait();
    });
  }
  asio::steady_timer timer_;
  notifier& notify_;
  const server& srv_;
  spdlog::logger& log_;
  const bool& stopping_;
  std::chrono::microseconds interval_;
  std::string last_status_;
};

// The daemon proper: the server on one io_context, the source feeding it, until a signal (or,
// with --exit-when-done, the end of a replay).
int serve(const config& c, bool exit_when_done) {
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
  signal_handler signals(io, c, log, stop);
  watchdog pet(io, notify, srv, *log, stopping);

  io.run();
  source->stop();
  log->info("knotstreamd stopped");
  return to_int(exit_code::ok);
}

int run(int argc, char** argv) {
  auto parsed = parse_command_line(argc, argv);
  if (const int* exit_code = std::get_if<int>(&parsed)) return *exit_code;
  const auto& cl = std::get<command_line>(parsed);
  const config c = load_config(cl);
  // Every file the configuration names, before anything starts, the same for --check-config: a
  // token file that cannot be read is a refused configuration, not a daemon that dies starting.
  const auto problems = check_config_files(c);
  for (const auto& p : problems) std::fprintf(stderr, "knotstreamd: error: %s\n", p.message.c_str());
  if (!problems.empty()) return to_int(problems.front().code);
  if (cl.check_only) {
    print_config(c);
    return to_int(exit_code::ok);
  }
  return serve(c, cl.exit_when_done);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const startup_error& e) {
    std::fprintf(stderr, "knotstreamd: error: %s\n", e.what());
    return to_int(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "knotstreamd: error: %s\n", e.what());
    return to_int(exit_code::failure);
  }
}
