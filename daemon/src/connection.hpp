#pragma once
// connection: one client's socket. A reader that decodes the client's records and hands each to
// the pure client_protocol, carrying out the actions it returns; a writer that sends what the
// client is owed (control replies first, then what its delivery_cursor says); and write_now, the
// fast path that puts a new record straight onto the socket of a client that is waiting for one.
#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <spdlog/logger.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "knotstream/daemon/client_protocol.hpp"
#include "knotstream/daemon/config.hpp"
#include "knotstream/daemon/delivery.hpp"
#include "knotstream/daemon/stall_watch.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/step_state.hpp"
#include "session_state.hpp"

namespace knotstream::daemon {

class connection;

/// What a connection uses of the server. Owned by the server; outlives every connection's use of
/// it (a connection abandoned by a destroyed server touches it no more).
struct connection_env {
  boost::asio::io_context& io;
  const config& cfg;
  spdlog::logger& log;
  std::span<const std::uint8_t> token;
  session_state& session;
  /// The STATS a client asked for.
  std::function<protocol::stats(const connection&)> stats;
  /// The connection closed: the registry forgets it.
  std::function<void(std::uint64_t id)> closed;
  /// True when delivery.max_clients clients are past their handshake.
  std::function<bool()> client_limit_reached;
};

class connection : public std::enable_shared_from_this<connection> {
 public:
  using clock_type = std::chrono::steady_clock;

  connection(connection_env& env, boost::asio::ip::tcp::socket s, std::uint64_t id);

  /// Send the CHALLENGE and start reading and writing.
  void start();
  /// Send ERROR and close (after the ERROR is written, or the closing grace).
  void fail(protocol::error_code code, const std::string& message, bool warn = true);
  /// Close now, without an ERROR.
  void close_now(const std::string& why);
  /// The server is destroyed: close the socket and stop, without logging or telling anyone.
  void abandon();
  /// Queue a control record (before any session record); closes a client whose replies pile up.
  void queue_control(const protocol::message& m);
  /// New records may be waiting: write them now if the fast path can, else wake the writer.
  void records_arrived();
  /// A HEARTBEAT when the client has had nothing for a while (subscribed, not writing).
  void heartbeat();
  /// Sample what the client has not acknowledged (stall_watch): the socket's send queue and the
  /// bytes the client acknowledged, plus whether the daemon holds more for it.
  void watch_delivery(clock_type::time_point now);
  /// True when bytes have waited for the client's acknowledgement for `timeout` (stall_watch).
  [[nodiscard]] bool stalled(clock_type::time_point now, clock_type::duration timeout) const noexcept {
    return stall_.stalled(now, timeout);
  }

  [[nodiscard]] std::uint64_t id() const noexcept { return id_; }
  /// "client 7 (10.0.0.5:51234, knotstream-record)".
  [[nodiscard]] std::string who() const;
  [[nodiscard]] bool open() const noexcept { return link_ == link::open; }
  [[nodiscard]] bool closing() const noexcept { return link_ == link::closing; }
  [[nodiscard]] bool closed() const noexcept { return link_ == link::closed; }
  [[nodiscard]] bool subscribed() const noexcept { return open() && protocol_.phase() == client_phase::subscribed; }
  /// No HELLO accepted yet: it has proved nothing (the listen.max_handshaking budget).
  [[nodiscard]] bool before_hello() const noexcept { return open() && protocol_.phase() == client_phase::handshake; }
  /// Past its HELLO (WELCOME sent), not closing: it counts against delivery.max_clients.
  [[nodiscard]] bool past_hello() const noexcept {
    return open() && (protocol_.phase() == client_phase::welcomed || protocol_.phase() == client_phase::subscribed);
  }
  /// Its IP address as peer_address.hpp counts it (unmapped bytes; empty when unknown).
  [[nodiscard]] const std::vector<std::uint8_t>& address() const noexcept { return address_; }
  [[nodiscard]] bool in_handshake() const noexcept {
    return open() && (protocol_.phase() == client_phase::handshake || protocol_.phase() == client_phase::welcomed);
  }
  [[nodiscard]] bool writing() const noexcept { return writing_; }
  /// True when it has nothing being written, queued or owed from the session's log.
  [[nodiscard]] bool drained() const;
  [[nodiscard]] clock_type::time_point accepted_at() const noexcept { return accepted_at_; }
  [[nodiscard]] clock_type::time_point write_started() const noexcept { return write_started_; }
  [[nodiscard]] clock_type::time_point last_write() const noexcept { return last_write_; }
  [[nodiscard]] clock_type::time_point closing_since() const noexcept { return closing_since_; }

  /// Milliseconds the client is behind the newest record.
  [[nodiscard]] double lag_ms() const;
  /// Bytes being written plus what the log holds beyond the client's cursor.
  [[nodiscard]] std::uint64_t queue_bytes() const;
  [[nodiscard]] std::uint64_t bytes_out() const noexcept { return bytes_out_; }
  /// The client's delivery, or nullptr before SUBSCRIBE/RESUME.
  [[nodiscard]] const delivery_cursor* cursor() const noexcept { return cursor_ ? &*cursor_ : nullptr; }

 private:
  enum class link : std::uint8_t { open, closing, closed };

  static boost::asio::awaitable<void> writer(std::shared_ptr<connection> self);
  static boost::asio::awaitable<void> reader(std::shared_ptr<connection> self);
  bool write_now();
  void fill(std::vector<session::shared_bytes>& hold, std::uint64_t& n);
  void serve_from_spool(const read_spool& sp, std::vector<session::shared_bytes>& hold, std::uint64_t& n,
                        std::uint64_t batch_max);
  void carry_out(const std::vector<client_action>& actions);
  [[nodiscard]] client_facts facts() const;
  /// `m` framed in the client's protocol version.
  [[nodiscard]] session::shared_bytes encode_for_client(const protocol::message& m, bool bare_sync = false) const;
  /// A logged record's bytes in the client's version: version 2 sends a SYNC bare to a client in
  /// step unless it is a seek point, and keeps track of whether the client is in step.
  [[nodiscard]] session::shared_bytes record_for_client(const session::logged_record& r);
  void append_spool_records(std::span<const std::uint8_t> v1, std::vector<session::shared_bytes>& hold, std::uint64_t& n);

  connection_env& env_;
  boost::asio::ip::tcp::socket sock_;
  boost::asio::steady_timer wake_;
  std::uint64_t id_;
  std::string peer_;
  std::vector<std::uint8_t> address_;
  link link_ = link::open;
  client_protocol protocol_;
  clock_type::time_point accepted_at_ = clock_type::now();
  clock_type::time_point write_started_{};
  clock_type::time_point last_write_ = clock_type::now();
  clock_type::time_point closing_since_{};
  bool writing_ = false;
  std::uint64_t inflight_ = 0;
  std::deque<session::shared_bytes> control_;
  std::uint64_t control_bytes_ = 0;
  std::optional<delivery_cursor> cursor_;
  std::uint64_t heartbeat_counter_ = 0;
  std::uint64_t bytes_out_ = 0;
  std::uint64_t spool_records_ = 0;
  clock_type::time_point oldest_in_write_{};  // logged_at of the first retained record being written
  // What write_now could not write at once (the rest of records already begun on the wire): the
  // writer sends it before anything else. carry_offset_: bytes of carry_[0] already written.
  std::vector<session::shared_bytes> carry_;
  std::size_t carry_offset_ = 0;
  std::vector<session::shared_bytes> now_hold_;  // write_now's scratch
  protocol::record_decoder decoder_;
  // The protocol version negotiated in the WELCOME: its framing for everything after it.
  std::uint16_t version_ = 1;
  // Version 2: whether the client is in step (docs/protocol.md §9.3), so that a SYNC can go to it
  // bare. A SKIP, and a (re)subscription, end that until the next SYNC, which then goes with its
  // state.
  protocol::step_state step_;
  stall_watch stall_;
};

}  // namespace knotstream::daemon
