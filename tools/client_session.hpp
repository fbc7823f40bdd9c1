#pragma once
/// \file
/// What the commands that talk to a running knotstreamd (record, tail, stats) share: the
/// HOST:PORT and --token-file options, the client options they make, and client_session, which
/// runs one client::connection on its own io_context with a periodic tick until the session
/// ends, the command stops it, or SIGINT/SIGTERM arrives.

#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "knotstream/client/connection.hpp"

namespace knotstream::tools {

/// "host:port" (also "[v6]:port"; an empty host is 127.0.0.1) into its parts. Throws
/// command_error (exit code 2) when it is not HOST:PORT with a port 1-65535.
std::pair<std::string, std::uint16_t> parse_endpoint(const std::string& text);

/// The token of a token file, without a trailing newline. Throws command_error when the file
/// cannot be read or is empty.
std::string read_token(const std::string& path);

/// The command-line options every client command takes.
struct server_args {
  std::string endpoint;    ///< HOST:PORT of the knotstreamd
  std::string token_file;  ///< the pre-shared token, or empty
  double handshake_timeout_s = 5;  ///< each handshake step; a silent peer is not a knotstream server
};

/// Add the positional HOST:PORT, --token-file and --handshake-timeout to a sub-command.
void add_server_options(CLI::App* cmd, server_args& args);

/// Client options from the command line: endpoint, token, name, role and delivery class.
/// Throws command_error on a bad endpoint or token file.
client::client_options make_client_options(const server_args& args, std::string client_name,
                                           protocol::role role, protocol::delivery delivery_class);

/// How a client_session ended.
struct session_outcome {
  bool end_received = false;  ///< the server's END arrived
  bool requested = false;     ///< stop() was called (by the command, a tick, or a signal)
  bool interrupted = false;   ///< SIGINT or SIGTERM
  int signal = 0;             ///< which of them, when interrupted
  bool connected = false;     ///< a handshake succeeded (a WELCOME arrived)
  std::string reason;         ///< the connection's last word ("session ended", "connect failed: ...")
  /// The last reason the connection gave for not streaming ("connect failed: ...",
  /// "no knotstream server at ..."): why it never connected, when !connected.
  std::string last_problem;
  /// Neither the session's end nor a stop the command asked for: the connection gave up.
  [[nodiscard]] bool failed() const { return !end_received && !requested; }
};

/// One connection to a knotstreamd, driven on the calling thread. Create, then run(); the
/// handler's callbacks and the tick run on that thread, and may call stop() and request_stats().
/// Not thread-safe; throws only what the callbacks throw (and std::bad_alloc).
class client_session {
 public:
  explicit client_session(client::client_options options);
  ~client_session();
  client_session(const client_session&) = delete;
  client_session& operator=(const client_session&) = delete;

  /// Called every tick period with the time since run() began; return false to stop.
  using tick_function = std::function<bool(std::chrono::steady_clock::duration elapsed)>;

  /// Connect and run until the connection stops. `on_tick` (may be empty) runs every `period`.
  session_outcome run(client::client_handler handler, std::chrono::milliseconds period, tick_function on_tick);
  /// Stop the connection (from a callback or a tick); run() returns once it has stopped.
  void stop();
  /// Ask the server for one STATS record (it arrives through the handler's on_record).
  void request_stats();
  /// Bytes received from the server so far on the current connection (0 outside run()).
  [[nodiscard]] std::uint64_t bytes_received() const;

 private:
  struct impl;
  std::unique_ptr<impl> impl_;
};

/// The newest value of each counter of the server's STATS records.
class server_counters {
 public:
  /// Take the entries of a STATS record (a record of any other type is ignored). True for STATS.
  bool update(const protocol::record& r);
  /// The named counter, or 0 when the server has not sent it (yet).
  [[nodiscard]] double get(const std::string& name) const;
  [[nodiscard]] bool empty() const { return values_.empty(); }

 private:
  std::map<std::string, double> values_;
};

/// A per-second rate of a growing count, over the interval since the previous call.
class rate_meter {
 public:
  /// Count from zero at `start`.
  explicit rate_meter(std::chrono::steady_clock::time_point start) : last_time_(start) {}
  /// The rate of `total` since the previous call (or since `start`); 0 for an empty interval.
  double per_second(std::uint64_t total, std::chrono::steady_clock::time_point now);

 private:
  std::uint64_t last_total_ = 0;
  std::chrono::steady_clock::time_point last_time_;
};

}  // namespace knotstream::tools
