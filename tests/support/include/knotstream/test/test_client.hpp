#pragma once
// A small blocking protocol client for the daemon's integration tests: handshake, subscribe or
// resume, read records. Deliberately independent of the daemon's code (it speaks the protocol
// through knotstream::protocol only, plus the daemon's HMAC helper for token tests).
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>

#include <chrono>
#include <iterator>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "knotstream/daemon/auth.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::test {

class test_client {
 public:
  explicit test_client(std::uint16_t port) : sock_(io_) {
    sock_.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    set_timeout(std::chrono::seconds(10));
  }

  void set_timeout(std::chrono::milliseconds t) {
    timeval tv{};
    tv.tv_sec = static_cast<long>(t.count() / 1000);
    tv.tv_usec = static_cast<long>((t.count() % 1000) * 1000);
    ::setsockopt(sock_.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }

  void send_bytes(const std::vector<std::uint8_t>& b) { boost::asio::write(sock_, boost::asio::buffer(b)); }
  void send(const protocol::message& m) {
    if (version_ >= 2) {  // after a version 2 WELCOME (docs/protocol.md §9.7)
      std::vector<std::uint8_t> b;
      if (auto ok = protocol::encode_compact_record(m, b); !ok) throw std::runtime_error(ok.err().message);
      send_bytes(b);
      return;
    }
    auto b = protocol::encode_record(m);
    if (!b) throw std::runtime_error(b.err().message);
    send_bytes(*b);
  }
  void send_preamble() {
    std::vector<std::uint8_t> p;
    protocol::encode_preamble(p);
    send_bytes(p);
  }

  /// Next record, or nullopt on EOF / timeout / decode error.
  std::optional<protocol::record> next() {
    while (pending_.empty()) {
      std::array<std::uint8_t, 16384> buf{};
      boost::system::error_code ec;
      const std::size_t n = sock_.read_some(boost::asio::buffer(buf), ec);
      if (ec || n == 0) return std::nullopt;
      bytes_received += n;
      std::vector<protocol::record> out;
      auto r = decoder_.feed(std::span(buf.data(), n), out);
      for (auto& x : out) pending_.push_back(std::move(x));
      if (r.status == protocol::decode_status::error) {
        failure = r.failure->describe();
        if (pending_.empty()) return std::nullopt;
      }
    }
    auto r = std::move(pending_.front());
    pending_.erase(pending_.begin());
    return r;
  }

  /// CHALLENGE, HELLO, WELCOME. Returns the WELCOME or throws with what came instead.
  protocol::welcome handshake(protocol::role r = protocol::role::recorder, std::vector<std::uint8_t> token = {},
                              std::string name = "test") {
    auto c = next();
    if (!c || !std::holds_alternative<protocol::challenge>(c->body)) throw std::runtime_error("no CHALLENGE");
    challenge = std::get<protocol::challenge>(c->body);
    send_preamble();
    protocol::hello h;
    h.max_version = offer_version;
    h.capabilities = protocol::k_cap_all;
    h.client_role = r;
    h.client_name = name;
    daemon::random_bytes(h.client_nonce);
    if (!token.empty()) h.proof = daemon::client_proof(token, challenge, h.client_nonce, r, name);
    send(h);
    auto w = next();
    if (!w) throw std::runtime_error("no WELCOME");
    if (auto* e = std::get_if<protocol::error_record>(&w->body)) {
      last_error = *e;
      throw std::runtime_error("ERROR " + std::to_string(e->code) + ": " + e->message);
    }
    if (!std::holds_alternative<protocol::welcome>(w->body)) throw std::runtime_error("not a WELCOME");
    version_ = std::get<protocol::welcome>(w->body).version;
    return std::get<protocol::welcome>(w->body);
  }

  /// Session records (and SKIPs) until END or `max` session records; other records are dropped.
  std::vector<protocol::record> read_session(std::size_t max = SIZE_MAX) {
    std::vector<protocol::record> out;
    std::size_t n = 0;
    while (n < max) {
      auto r = next();
      if (!r) break;
      if (auto* e = std::get_if<protocol::error_record>(&r->body)) {
        last_error = *e;
        break;
      }
      const bool session = protocol::session_seq(r->body).has_value();
      if (!session && !std::holds_alternative<protocol::skip>(r->body)) continue;
      out.push_back(*r);
      if (session) ++n;
      if (std::holds_alternative<protocol::end>(r->body)) break;
    }
    return out;
  }

  /// PING, then records until its PONG: the server handles a connection's records in order, so
  /// once the PONG is here it has handled everything sent before (a SUBSCRIBE has taken effect).
  /// Other records read meanwhile stay queued for next(). False when no PONG came.
  bool round_trip() {
    const std::uint64_t id = ++pings_;
    send(protocol::ping{id, 0});
    std::vector<protocol::record> meanwhile;
    bool answered = false;
    while (auto r = next()) {
      if (const auto* p = std::get_if<protocol::pong>(&r->body); p != nullptr && p->id == id) {
        answered = true;
        break;
      }
      meanwhile.push_back(std::move(*r));
    }
    pending_.insert(pending_.begin(), std::make_move_iterator(meanwhile.begin()),
                    std::make_move_iterator(meanwhile.end()));
    return answered;
  }

  void close() {
    boost::system::error_code ec;
    sock_.shutdown(boost::asio::ip::tcp::socket::shutdown_both, ec);
    sock_.close(ec);
  }

  boost::asio::ip::tcp::socket& socket() { return sock_; }

  protocol::challenge challenge;
  /// The highest protocol version the HELLO offers (1: a version 1 client, as knotstream 0.1).
  std::uint16_t offer_version = 1;
  /// Bytes read from the socket so far.
  std::uint64_t bytes_received = 0;
  std::optional<protocol::error_record> last_error;
  std::string failure;

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket sock_;
  protocol::record_decoder decoder_{protocol::decoder_options{
      .expect_preamble = true, .max_body_length = protocol::k_max_body_length, .validate_session = false,
      .follow_welcome = true}};
  std::uint16_t version_ = 1;
  std::vector<protocol::record> pending_;
  std::uint64_t pings_ = 0;
};

}  // namespace knotstream::test
