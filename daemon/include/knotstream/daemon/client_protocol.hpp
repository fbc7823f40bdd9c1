#pragma once
/// \file
/// client_protocol: what knotstreamd does with each record a client sends (docs/protocol.md §5,
/// §4.4–§4.10), as a state machine that returns actions. Pure: no sockets, clocks or logging —
/// the server passes in the facts it needs (the time, the session's labels and next seq, whether
/// it ended) and carries the actions out (daemon/src/connection.cpp). Single-threaded.
///
/// The handshake: CHALLENGE (greeting()), then HELLO (version, role, proof) -> WELCOME, then
/// SUBSCRIBE or RESUME -> delivery; PING, HEARTBEAT, STATS_REQUEST and SYNC_REQUEST at any time
/// after the HELLO. Anything else, or a second SUBSCRIBE, is an ERROR that closes the client.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/daemon/delivery.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::daemon {

/// Where a client is in the protocol.
enum class client_phase : std::uint8_t {
  handshake = 0,   ///< CHALLENGE sent, waiting for HELLO
  welcomed = 1,    ///< WELCOME sent, waiting for SUBSCRIBE or RESUME
  subscribed = 2,  ///< records flow
  ended = 3,       ///< failed or closed: nothing more is read
};

/// Queue this record for the client (WELCOME, PONG, HEARTBEAT reply).
struct send_message {
  protocol::message message;
};
/// Queue a STATS record for the client (the shell has the counters).
struct send_stats {};
/// A SYNC_REQUEST: the client's next SYNC goes to it with its state (docs/protocol.md §4.10); the
/// session makes no SYNC for it. `rate_limited`: one was honoured less than
/// k_sync_request_interval_ns ago: count it and do nothing else.
struct request_sync {
  bool rate_limited = false;
};
/// A client's SYNC_REQUESTs are honoured at most once per this (the server's steady clock).
inline constexpr std::int64_t k_sync_request_interval_ns = 100'000'000;
/// Start delivering: join the session (resume_after empty) or resume after that seq.
struct start_delivery {
  delivery_class cls = delivery_class::live;
  std::optional<std::uint64_t> resume_after;
};
/// Send ERROR code/message, then close. `warn`: log it as a warning (else as information).
struct fail_client {
  protocol::error_code code = protocol::error_code::malformed;
  std::string message;
  bool warn = true;
};
/// Close at once, without an ERROR (the client sent one).
struct close_client {
  std::string why;
};
/// A line for the log, about this client (the shell names the client in front of it).
struct log_info {
  std::string text;
};

using client_action = std::variant<send_message, send_stats, request_sync, start_delivery, fail_client, close_client, log_info>;

/// What the server knows when a client's record arrives.
struct client_facts {
  std::int64_t monotonic_ns = 0;  ///< the server's steady clock now (PONG, WELCOME)
  std::int64_t utc_ns = 0;        ///< the server's UTC clock now (WELCOME)
  bool session_started = false;   ///< a DESCRIPTOR exists (WELCOME's descriptor epoch 1, else 0)
  /// The session's channel labels, for a SUBSCRIBE's patterns; nullptr before the session starts
  /// (then every pattern is accepted).
  const std::vector<std::string>* labels = nullptr;
  std::uint64_t next_seq = 0;     ///< the seq the session's next record gets
  bool session_ended = false;     ///< END is the session's last record
  /// delivery.max_clients clients are past their handshake: a HELLO now is refused (too_many_clients).
  bool client_limit_reached = false;
  std::uint32_t max_clients = 0;  ///< that limit, for the ERROR's message
};

class client_protocol {
 public:
  /// A new client of session `session`: `server_nonce` fresh and random (the shell's), `token`
  /// the pre-shared token (empty: no authentication; the shell only admits loopback clients then).
  client_protocol(const protocol::session_id& session, const protocol::nonce& server_nonce,
                  std::span<const std::uint8_t> token);

  /// The bytes the server sends first: the stream preamble and the CHALLENGE.
  [[nodiscard]] std::vector<std::uint8_t> greeting() const;
  /// The CHALLENGE sent in greeting().
  [[nodiscard]] const protocol::challenge& challenge() const noexcept { return challenge_; }

  /// A record from the client: what to do, in order. Nothing once ended.
  [[nodiscard]] std::vector<client_action> on_record(const protocol::record& r, const client_facts& facts);
  /// The client's bytes did not decode (`f` from the stream decoder): ERROR malformed, or
  /// unsupported_version when the preamble itself is wrong.
  [[nodiscard]] std::vector<client_action> on_malformed(const error& f);
  /// The shell closed the client (timeouts, write errors, shutdown): nothing more is handled.
  void end() noexcept { phase_ = client_phase::ended; }

  [[nodiscard]] client_phase phase() const noexcept { return phase_; }
  /// The HELLO's client name ("" before it).
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] protocol::role role() const noexcept { return role_; }

 private:
  void on_hello(const protocol::hello& h, const client_facts& facts, std::vector<client_action>& out);
  void on_subscribe(protocol::delivery cls, const std::vector<std::string>& patterns, const protocol::resume* r,
                    const client_facts& facts, std::vector<client_action>& out);
  void fail(protocol::error_code code, std::string message, std::vector<client_action>& out, bool warn = true);

  protocol::challenge challenge_;
  std::vector<std::uint8_t> token_;
  client_phase phase_ = client_phase::handshake;
  std::string name_;
  protocol::role role_ = protocol::role::viewer;
  std::optional<std::int64_t> last_sync_request_ns_;  // the last SYNC_REQUEST honoured
};

/// "viewer", "recorder", "control".
[[nodiscard]] const char* role_name(protocol::role r) noexcept;

}  // namespace knotstream::daemon
