#include "knotstream/client/connection.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include <deque>
#include <exception>
#include <mutex>

#include "knotstream/client/auth.hpp"
#include "knotstream/client/backoff.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/handshake.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::client {

namespace asio = boost::asio;
using asio::awaitable;
using asio::ip::tcp;
using namespace asio::experimental::awaitable_operators;
namespace proto = knotstream::protocol;

const char* to_string(connection_state s) noexcept {
  switch (s) {
    case connection_state::connecting: return "connecting";
    case connection_state::handshaking: return "handshaking";
    case connection_state::streaming: return "streaming";
    case connection_state::waiting: return "waiting";
    case connection_state::stopped: return "stopped";
  }
  return "unknown";
}

namespace {

constexpr auto k_tuple = asio::as_tuple(asio::use_awaitable);

std::int64_t monotonic_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// One TCP connection attempt: its socket and its write queue. Shared with the writer
// coroutine, so a late write completion never touches the next connection's socket.
struct link {
  explicit link(const asio::any_io_executor& ex) : socket(ex) {}
  tcp::socket socket;
  std::deque<std::vector<std::uint8_t>> queue;
  bool writing = false;
  std::uint16_t version = 1;  // the negotiated protocol version: its framing after WELCOME
  std::vector<std::uint8_t> read_buffer = std::vector<std::uint8_t>(64 * 1024);
};

// Why next_record() returned nothing.
struct read_failure {
  std::string why;
  bool timed_out = false;  // nothing arrived for the timeout
  bool malformed = false;  // the bytes are not valid records
};

// How one connection attempt ended.
struct outcome {
  std::string reason;
  bool fatal = false;  // do not reconnect (auth failure, no common version, stop())
  bool ended = false;  // the session ended (END)
};

}  // namespace

struct connection::impl : std::enable_shared_from_this<impl> {
  impl(asio::any_io_executor e, client_options o, client_handler h)
      : ex(std::move(e)), opts(std::move(o)), handler(std::move(h)), delay(ex),
        retry(opts.backoff_initial, opts.backoff_max) {
    if (opts.resume_state) {
      state = *opts.resume_state;
      have_state = state.last_seq().has_value();
    }
  }

  asio::any_io_executor ex;
  client_options opts;
  client_handler handler;
  asio::steady_timer delay;
  backoff retry;
  std::shared_ptr<link> current;
  bool stopped = false;
  bool started = false;
  bool streaming = false;
  bool ever_connected = false;      // a handshake succeeded: from then on, retry without bound
  std::uint32_t failed_attempts = 0;  // before the first successful handshake
  proto::session_validator state;  // the session as received so far, across connections
  bool have_state = false;
  std::uint64_t next_ping = 1;
  mutable std::mutex counters_mutex;
  client_counters stats;

  void set_state(connection_state s, const std::string& why) {
    if (handler.on_state) handler.on_state(s, why);
  }

  void count(const std::function<void(client_counters&)>& f) {
    std::lock_guard lock(counters_mutex);
    f(stats);
  }

  void send(const std::shared_ptr<link>& l, std::vector<std::uint8_t> bytes) {
    l->queue.push_back(std::move(bytes));
    if (l->writing) return;
    l->writing = true;
    asio::co_spawn(ex, write_loop(l), asio::detached);
  }

  void send(const std::shared_ptr<link>& l, const proto::message& m) {
    if (l->version >= 2) {
      std::vector<std::uint8_t> bytes;
      if (proto::encode_compact_record(m, bytes)) send(l, std::move(bytes));
      return;
    }
    auto bytes = proto::encode_record(m);
    if (bytes) send(l, std::move(*bytes));
  }

  static awaitable<void> write_loop(std::shared_ptr<link> l) {
    while (!l->queue.empty()) {
      auto [ec, n] = co_await asio::async_write(l->socket, asio::buffer(l->queue.front()), k_tuple);
      (void)n;
      if (ec) {
        l->queue.clear();
        boost::system::error_code ignored;
        l->socket.close(ignored);
        break;
      }
      l->queue.pop_front();
    }
    l->writing = false;
  }

  // The next decoded record, reading more bytes as needed; nullopt with `why` on a timeout, a
  // socket error or a decoding error.
  awaitable<std::optional<proto::record>> next_record(link& l, proto::record_decoder& decoder,
                                                      std::vector<proto::record>& queue, std::size_t& pos,
                                                      std::chrono::milliseconds timeout, read_failure& why) {
    while (pos == queue.size()) {
      queue.clear();
      pos = 0;
      if (decoder.failed()) {
        why = {"malformed data from server: " + decoder.failure()->describe(), false, true};
        co_return std::nullopt;
      }
      asio::steady_timer timer(ex, timeout);
      auto r = co_await (l.socket.async_read_some(asio::buffer(l.read_buffer), k_tuple) || timer.async_wait(k_tuple));
      if (r.index() == 1) {
        why = {"timed out after " + std::to_string(timeout.count()) + " ms without data", true};
        co_return std::nullopt;
      }
      auto [ec, n] = std::get<0>(r);
      if (ec) {
        why = {ec == asio::error::eof ? std::string("server closed the connection") : ec.message()};
        co_return std::nullopt;
      }
      count([n = n](client_counters& c) { c.bytes_in += n; });
      // Records decoded before an error are still handed out; the error is reported when
      // they are used up.
      (void)decoder.feed(std::span(l.read_buffer).first(n), queue);
    }
    co_return std::move(queue[pos++]);
  }

  awaitable<outcome> attempt() {
    set_state(connection_state::connecting, opts.host + ":" + std::to_string(opts.port));
    auto l = std::make_shared<link>(ex);
    current = l;
    streaming = false;

    tcp::resolver resolver(ex);
    const std::string service = std::to_string(opts.port);  // named: no temporaries in co_await (GCC 12)
    auto [rec, endpoints] = co_await resolver.async_resolve(opts.host, service, k_tuple);
    if (rec) co_return outcome{"cannot resolve " + opts.host + ": " + rec.message()};
    if (stopped) co_return outcome{"stopped", true};
    {
      asio::steady_timer timer(ex, opts.connect_timeout);
      auto r = co_await (asio::async_connect(l->socket, endpoints, k_tuple) || timer.async_wait(k_tuple));
      if (r.index() == 1) co_return outcome{"connect timed out"};
      if (auto ec = std::get<0>(std::get<0>(r)); ec) co_return outcome{"connect failed: " + ec.message()};
    }
    if (stopped) co_return outcome{"stopped", true};

    set_state(connection_state::handshaking, "");
    proto::record_decoder decoder({.expect_preamble = true,
                                   .max_body_length = opts.max_body_length,
                                   .validate_session = true,
                                   .follow_welcome = true});
    std::vector<proto::record> queue;
    std::size_t pos = 0;
    read_failure why;

    // A peer that says nothing in time, or something that is not knotstream, before any
    // handshake has succeeded: the address is wrong (another service's port); retrying will not
    // make it a knotstream server. A peer that closes at once may be a server starting or
    // stopping: that is one failed attempt.
    const auto not_knotstream = [&](const std::string& what) {
      return outcome{"no knotstream server at " + opts.host + ":" + std::to_string(opts.port) + " (" + what + ")",
                     !ever_connected};
    };
    auto first = co_await next_record(*l, decoder, queue, pos, opts.handshake_timeout, why);
    if (!first) {
      if (why.timed_out || why.malformed) co_return not_knotstream("handshake: " + why.why);
      co_return outcome{"handshake: " + why.why};
    }
    if (const auto* e = std::get_if<proto::error_record>(&first->body)) co_return server_error(*e);
    const auto* ch = std::get_if<proto::challenge>(&first->body);
    if (!ch)
      co_return not_knotstream("handshake: expected CHALLENGE, got " +
                               std::string(proto::to_string(proto::type_of(first->body))));
    const proto::challenge challenge = *ch;
    if (!proto::negotiate_version(1, proto::k_protocol_version, challenge.min_version, challenge.max_version))
      co_return outcome{"no common protocol version with the server", true};
    if (challenge.auth_required && !opts.token) co_return outcome{"the server requires a token", true};

    proto::hello hello;
    hello.min_version = 1;
    hello.max_version = proto::k_protocol_version;
    hello.capabilities = proto::k_cap_all;
    hello.client_role = opts.client_role;
    hello.client_name = opts.client_name;
    hello.client_nonce = random_nonce();
    if (opts.token)
      hello.proof = client_proof(*opts.token, challenge.server_nonce, hello.client_nonce, challenge.session,
                                 opts.client_role, opts.client_name);
    std::vector<std::uint8_t> out;
    proto::encode_preamble(out);
    if (auto ok = proto::encode(hello, out); !ok) co_return outcome{"cannot encode HELLO: " + ok.err().message, true};
    send(l, std::move(out));

    auto second = co_await next_record(*l, decoder, queue, pos, opts.handshake_timeout, why);
    if (!second) co_return outcome{"handshake: " + why.why};
    if (const auto* e = std::get_if<proto::error_record>(&second->body)) co_return server_error(*e);
    const auto* wp = std::get_if<proto::welcome>(&second->body);
    if (!wp) co_return outcome{"handshake: expected WELCOME, got " + std::string(proto::to_string(proto::type_of(second->body)))};
    const proto::welcome welcome = *wp;
    if (welcome.version < 1 || welcome.version > proto::k_protocol_version ||
        welcome.version > challenge.max_version || welcome.version < challenge.min_version)
      co_return outcome{"the server chose protocol version " + std::to_string(welcome.version) +
                            ", which is not one both sides offered", true};
    l->version = welcome.version;  // the records after WELCOME are framed in this version
    if (opts.token) {
      const auto expected = server_proof(*opts.token, challenge.server_nonce, hello.client_nonce, challenge.session,
                                         opts.client_role);
      if (!proto::proofs_equal(expected, welcome.proof)) co_return outcome{"the server's proof is wrong", true};
    }
    retry.reset();
    ever_connected = true;
    if (handler.on_welcome) handler.on_welcome(welcome);

    const bool resuming =
        opts.subscribe && have_state && state.session() && *state.session() == welcome.session && state.last_seq();
    if (!opts.subscribe) {
      // Handshake only: the caller asks for what it wants (STATS, PING).
    } else if (resuming) {
      decoder.set_validator(state);
      send(l, proto::resume{welcome.session, *state.last_seq(), opts.delivery_class, opts.channels});
    } else {
      state = proto::session_validator{};
      have_state = false;
      send(l, proto::subscribe{opts.delivery_class, opts.channels});
    }
    count([resuming](client_counters& c) {
      ++c.connects;
      if (resuming) ++c.resumes;
    });
    streaming = true;
    set_state(connection_state::streaming, !opts.subscribe ? "connected" : resuming ? "resumed" : "subscribed");

    for (;;) {
      auto r = co_await next_record(*l, decoder, queue, pos, opts.idle_timeout, why);
      if (!r) co_return outcome{why.why};
      if (const auto* hb = std::get_if<proto::heartbeat>(&r->body)) {
        if (!hb->reply) {
          send(l, proto::heartbeat{hb->counter, true});
          count([](client_counters& c) { ++c.heartbeats_answered; });
        }
        continue;
      }
      if (const auto* p = std::get_if<proto::ping>(&r->body)) {
        const auto now = monotonic_ns();
        send(l, proto::pong{p->id, p->origin_ns, now, now});
        continue;
      }
      // Account for exactly the records handed out, so a reconnection resumes right after the
      // last one the caller saw (the decoder already validated it: this cannot fail).
      (void)state.check(r->body);
      have_state = state.last_seq().has_value();
      const auto seq = proto::session_seq(r->body);
      count([&seq](client_counters& c) {
        ++c.records;
        if (seq) c.last_seq = seq;
      });
      if (handler.on_record) handler.on_record(*r);
      if (stopped) co_return outcome{"stopped", true};
      if (std::holds_alternative<proto::end>(r->body)) co_return outcome{"session ended", false, true};
      if (const auto* e = std::get_if<proto::error_record>(&r->body)) co_return server_error(*e);
    }
  }

  static outcome server_error(const proto::error_record& e) {
    const auto code = static_cast<proto::error_code>(e.code);
    // Refusals that a retry would only repeat (a subscription that matches no channel stays so).
    const bool fatal = code == proto::error_code::auth_failed || code == proto::error_code::forbidden ||
                       code == proto::error_code::unsupported_version || code == proto::error_code::bad_subscription;
    return outcome{"server error " + std::to_string(e.code) + ": " + e.message, fatal};
  }

  awaitable<void> run() {
    auto self = shared_from_this();
    for (;;) {
      const outcome o = co_await attempt();
      if (current) {
        boost::system::error_code ignored;
        current->socket.close(ignored);
        current.reset();
      }
      streaming = false;
      if (stopped || o.fatal || o.ended || !opts.reconnect) {
        set_state(connection_state::stopped, stopped ? std::string("stopped") : o.reason);
        co_return;
      }
      if (!ever_connected && opts.initial_attempts > 0 && ++failed_attempts >= opts.initial_attempts) {
        set_state(connection_state::stopped, o.reason + " (gave up after " + std::to_string(failed_attempts) +
                                                 (failed_attempts == 1 ? " attempt)" : " attempts)"));
        co_return;
      }
      const auto wait = retry.next();
      set_state(connection_state::waiting, o.reason + "; retrying in " + std::to_string(wait.count()) + " ms");
      delay.expires_after(wait);
      co_await delay.async_wait(k_tuple);
      if (stopped) {
        set_state(connection_state::stopped, "stopped");
        co_return;
      }
    }
  }
};

connection::connection(asio::any_io_executor executor, client_options options, client_handler handler)
    : impl_(std::make_shared<impl>(std::move(executor), std::move(options), std::move(handler))) {}

connection::~connection() { stop(); }

void connection::start() {
  asio::post(impl_->ex, [self = impl_] {
    if (self->started || self->stopped) return;
    self->started = true;
    asio::co_spawn(self->ex, self->run(), [self](std::exception_ptr e) {
      if (!e) return;
      std::string what = "unknown exception";
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        what = x.what();
      } catch (...) {
      }
      self->stopped = true;
      self->set_state(connection_state::stopped, "stopped by an exception: " + what);
    });
  });
}

void connection::stop() {
  asio::post(impl_->ex, [self = impl_] {
    self->stopped = true;
    self->delay.cancel();
    if (self->current) {
      boost::system::error_code ignored;
      self->current->socket.close(ignored);
    }
  });
}

void connection::request_stats() {
  asio::post(impl_->ex, [self = impl_] {
    if (self->current && self->streaming) self->send(self->current, proto::stats_request{});
  });
}

void connection::request_sync() {
  asio::post(impl_->ex, [self = impl_] {
    if (self->current && self->streaming) self->send(self->current, proto::sync_request{});
  });
}

void connection::ping() {
  asio::post(impl_->ex, [self = impl_] {
    if (self->current && self->streaming) self->send(self->current, proto::ping{self->next_ping++, monotonic_ns()});
  });
}

client_counters connection::counters() const {
  std::lock_guard lock(impl_->counters_mutex);
  return impl_->stats;
}

}  // namespace knotstream::client
