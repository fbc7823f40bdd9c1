#pragma once
/// \file
/// connection: the Asio client of a knotstream server (docs/protocol.md). It connects, does the
/// handshake (challenge-response with an optional pre-shared token), subscribes, answers
/// heartbeats and pings, hands every data record to the caller, and after a disconnect
/// reconnects with backoff and RESUMEs from the last sequence number it received, so the caller
/// sees each session record exactly once, or a SKIP stating what it missed. A server that cannot
/// be reached at first, is not a knotstream server, or refuses the subscription (ERROR
/// auth_failed, forbidden, unsupported_version, bad_subscription) ends it with the reason.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/any_io_executor.hpp>

#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/session_validator.hpp"

namespace knotstream::client {

/// What and how to connect. Plain value type.
struct client_options {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;
  std::string client_name = "knotstream-client";
  /// The defaults are a recorder taking every record (lossless), which a default knotstreamd
  /// accepts from a loopback client (docs/protocol.md §4.4: delivery `record` is for the roles
  /// recorder and control). A display that prefers the newest data sets role viewer and delivery live.
  protocol::role client_role = protocol::role::recorder;
  std::optional<std::string> token;  ///< pre-shared token; never sent, only proven
  protocol::delivery delivery_class = protocol::delivery::record;
  std::vector<std::string> channels;  ///< labels or globs; empty = every channel
  std::chrono::milliseconds connect_timeout{3000};
  /// How long each step of the handshake (CHALLENGE, then WELCOME) may take. A peer that
  /// accepts the connection but sends no CHALLENGE in time, or bytes that are not knotstream, is
  /// not a knotstream server: before the first successful handshake that ends the connection
  /// (state stopped) at once; afterwards it is one failed attempt of a reconnection.
  std::chrono::milliseconds handshake_timeout{5000};
  /// Attempts before the first successful handshake: after this many failures (refused, timed
  /// out, an ERROR reply) the connection stops with the last reason. 0 = retry forever. Once a
  /// handshake has succeeded, a lost connection is retried without bound (`reconnect`).
  std::uint32_t initial_attempts = 5;
  std::chrono::milliseconds idle_timeout{5000};  ///< nothing received for this long: reconnect
  std::chrono::milliseconds backoff_initial{100};
  std::chrono::milliseconds backoff_max{5000};
  bool reconnect = true;
  /// false: after the handshake send neither SUBSCRIBE nor RESUME; no session records arrive,
  /// only what the client asks for (STATS, PONG). For one-shot queries such as counters.
  bool subscribe = true;
  std::uint32_t max_body_length = protocol::k_max_body_length;
  /// Continue a session already partly received (e.g. read back from a recording file being
  /// appended to): the first connection RESUMEs after its last sequence number.
  std::optional<protocol::session_validator> resume_state;
};

/// Where the connection is.
enum class connection_state : std::uint8_t {
  connecting = 0,
  handshaking = 1,
  streaming = 2,
  waiting = 3,  ///< disconnected, waiting for the backoff delay
  stopped = 4,  ///< stop() was called, the session ended, or a fatal error (auth, version)
};

const char* to_string(connection_state s) noexcept;

/// Callbacks, all invoked on the connection's executor (the io_context thread). Any may be empty.
struct client_handler {
  /// Every record after the handshake except HEARTBEAT: DESCRIPTOR, KNOTS, SYNC, GAP, DROP,
  /// SKIP, TIME, DEVICE_EVENT, END, STATS, PONG, ERROR and unknown types. Session records
  /// arrive in sequence, each once across reconnections.
  std::function<void(const protocol::record&)> on_record;
  /// State changes, with a reason for a human ("connection refused", "idle timeout").
  std::function<void(connection_state, const std::string&)> on_state;
  /// The server's WELCOME of each connection.
  std::function<void(const protocol::welcome&)> on_welcome;
};

/// Counters of a connection; read with connection::counters() (thread-safe snapshot).
struct client_counters {
  std::uint64_t connects = 0;           ///< successful handshakes
  std::uint64_t resumes = 0;            ///< handshakes followed by RESUME
  std::uint64_t records = 0;            ///< records handed to on_record
  std::uint64_t bytes_in = 0;
  std::uint64_t heartbeats_answered = 0;
  std::optional<std::uint64_t> last_seq;  ///< last session record received
};

/// A client connection. Create, start(), and stop() before destroying the io_context. All
/// public functions are thread-safe (they post to the executor). Never throws from callbacks'
/// context; exceptions thrown by the caller's callbacks stop the connection.
class connection {
 public:
  connection(boost::asio::any_io_executor executor, client_options options, client_handler handler);
  ~connection();
  connection(const connection&) = delete;
  connection& operator=(const connection&) = delete;

  /// Begin connecting (and reconnecting, per the options).
  void start();
  /// Close the socket, cancel timers and reconnection; on_state(stopped) follows.
  void stop();
  /// Ask the server for one STATS record.
  void request_stats();
  /// Ask the server for a SYNC point.
  void request_sync();
  /// Send a PING stamped with the local monotonic clock; the PONG goes to on_record.
  void ping();

  [[nodiscard]] client_counters counters() const;

 private:
  struct impl;
  std::shared_ptr<impl> impl_;
};

}  // namespace knotstream::client
