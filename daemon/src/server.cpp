// server: knotstreamd's network shell, put together from parts with one job each (in the manner
// of Asio's HTTP server example):
//   source_bridge       the source's thread -> the io_context (frame_sink)
//   session_state       pipeline, retention log, spool, counters
//   connection          one client's socket; the protocol decisions are client_protocol's (pure)
//   connection_manager  who is connected: sweep, drain, stop
//   metrics_http        the Prometheus endpoint; the counters are counters.hpp's one table
// This file: the listener, the sweep timer, shutdown, and the public face.
#include "knotstream/daemon/server.hpp"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/steady_timer.hpp>
#include <spdlog/spdlog.h>

#include <sstream>

#include "connection_manager.hpp"
#include "knotstream/daemon/counters.hpp"
#include "knotstream/daemon/peer_address.hpp"
#include "metrics_http.hpp"
#include "net.hpp"
#include "session_state.hpp"
#include "source_bridge.hpp"

namespace knotstream::daemon {
namespace {

namespace asio = boost::asio;
using net::clock_type;
using net::tcp;
using net::use_tuple;

constexpr auto k_sweep_interval = std::chrono::milliseconds(200);

}  // namespace

struct server::impl : std::enable_shared_from_this<server::impl> {
  asio::io_context& io;
  config cfg;
  std::vector<std::uint8_t> token;
  std::shared_ptr<spdlog::logger> log;
  tcp::acceptor acceptor;
  asio::steady_timer sweep_timer;
  std::shared_ptr<session_state> session;
  std::shared_ptr<source_bridge> bridge;
  std::shared_ptr<metrics_http> metrics;
  connection_manager clients;
  connection_env env;
  const drivers::frame_source* source = nullptr;  // attach(): its counters go into STATS and metrics
  bool stopping = false;
  std::function<void()> shutdown_done;
  clock_type::time_point shutdown_deadline{};

  impl(asio::io_context& i, const config& c, std::vector<std::uint8_t> t, std::shared_ptr<spdlog::logger> l)
      : io(i), cfg(c), token(std::move(t)), log(std::move(l)), acceptor(i), sweep_timer(i),
        session(std::make_shared<session_state>(cfg, log)),
        bridge(std::make_shared<source_bridge>(i, std::weak_ptr<source_listener>(session))),
        env{i, cfg, *log, token, *session, [this](const connection& c) { return stats_for(&c); },
            [this](std::uint64_t id) { clients.remove(id); },
            [this] { return clients.past_hello() >= cfg.delivery.max_clients; }} {
    session->on_records = [this] { clients.records_arrived(); };
  }

  void start();
  static asio::awaitable<void> accept_loop(std::shared_ptr<impl> self);
  void admit(tcp::socket sock);
  void schedule_sweep();
  void sweep();
  void maybe_finish_shutdown();

  // ---- counters (rendered by counters.hpp from its one table) ------------------------------
  template <class F>
  auto with_sources(F f) const {
    const session::session_counters none;
    const auto* p = session->pipeline();
    const drivers::source_stats src = source != nullptr ? source->stats() : drivers::source_stats{};
    const auto* sp = session->spool_file();
    const counter_sources s{p != nullptr ? p->counters() : none,
                            src,
                            session->counters,
                            sp != nullptr ? &sp->status() : nullptr,
                            cfg.codec.error_bound_mm,
                            clients.size(),
                            session->retention().next_seq(),
                            session->retention().bytes(),
                            session->ended(),
                            clients.before_hello().size()};
    return f(s);
  }
  [[nodiscard]] client_values values_of(const connection& c) const {
    const auto* cur = c.cursor();
    return client_values{c.id(),
                         c.queue_bytes(),
                         c.lag_ms(),
                         cur != nullptr ? cur->counters().records_skipped : 0,
                         c.bytes_out(),
                         c.lag_ms() + double(cfg.codec.max_latency.count()),
                         cur != nullptr ? cur->next_seq() : 0};
  }
  [[nodiscard]] protocol::stats stats_for(const connection* c) const {
    const latency_sources l{session->processing, session->delivery};
    if (c == nullptr) return with_sources([&](const counter_sources& s) { return render_stats(s, l, nullptr); });
    const auto v = values_of(*c);
    return with_sources([&](const counter_sources& s) { return render_stats(s, l, &v); });
  }
  [[nodiscard]] std::string metrics_text() const {
    std::vector<client_values> per_client;
    for (const auto& [id, c] : clients.all()) per_client.push_back(values_of(*c));
    const latency_sources l{session->processing, session->delivery};
    return with_sources([&](const counter_sources& s) { return render_prometheus(s, l, per_client); });
  }
};

void server::impl::start() {
  net::listen_on(acceptor, cfg.listen.address, cfg.listen.port, "listen");
  log->info("listening on {}:{}{}", cfg.listen.address, acceptor.local_endpoint().port(),
            token.empty() ? " (no token: loopback clients only)" : " (token authentication)");
  asio::co_spawn(io, accept_loop(shared_from_this()), asio::detached);
  if (cfg.listen.metrics_port != 0 || cfg.listen.metrics_enabled) {
    metrics = std::make_shared<metrics_http>(io, [w = weak_from_this()] {
      auto s = w.lock();
      return s ? s->metrics_text() : std::string();
    });
    metrics->start(cfg.listen.metrics_address, cfg.listen.metrics_port);
    log->info("Prometheus metrics on http://{}:{}/metrics", cfg.listen.metrics_address, metrics->port());
  }
  schedule_sweep();
}

asio::awaitable<void> server::impl::accept_loop(std::shared_ptr<impl> self) {
  for (;;) {
    auto [ec, sock] = co_await self->acceptor.async_accept(use_tuple);
    if (ec) {
      if (ec == asio::error::operation_aborted || !self->acceptor.is_open()) co_return;
      self->log->warn("accept: {}", ec.message());
      continue;
    }
    if (!self->stopping) self->admit(std::move(sock));
  }
}

void server::impl::admit(tcp::socket sock) {
  // The kernel's send buffer is bounded by the client's queue: otherwise megabytes would sit in
  // it, defeating a live client's latency. (The stall timeout counts what the client has not
  // acknowledged, stall_watch, so the buffer's size does not hide a stalled client from it.)
  boost::system::error_code e;
  const auto sndbuf = static_cast<int>(std::clamp<std::uint64_t>(cfg.delivery.client_queue_bytes, 16u << 10, 4u << 20));
  sock.set_option(asio::socket_base::send_buffer_size(sndbuf), e);
  sock.set_option(tcp::no_delay(true), e);
  sock.non_blocking(true, e);  // connection::write_now writes without blocking
  boost::system::error_code e2;
  const auto remote = sock.remote_endpoint(e2);
  // An IPv6 listener (`::`) sees IPv4 loopback as ::ffff:127.0.0.1: loopback all the same.
  const bool loopback = !e2 && is_loopback(net::address_bytes(remote.address()));
  const bool refused = token.empty() && !loopback;
  auto c = std::make_shared<connection>(env, std::move(sock), clients.next_id());
  // Connections that have proved nothing yet have their own budget, per address too: a new one
  // beyond it closes the oldest, so idle connections never keep an authenticated client out
  // (delivery.max_clients counts clients past their HELLO: client_protocol checks it there). One
  // refused at once makes no room: it takes none.
  if (auto victim = refused ? std::nullopt : handshake_to_evict(clients.before_hello(), c->address(), cfg.listen.max_handshaking,
                                       cfg.listen.max_handshaking_per_address)) {
    if (auto v = clients.find(*victim)) {
      session->counters.handshakes_evicted += 1;
      v->fail(protocol::error_code::too_many_clients,
              "too many connections in their handshake (listen.max_handshaking " + std::to_string(cfg.listen.max_handshaking) +
                  ", per address " + std::to_string(cfg.listen.max_handshaking_per_address) + "): the oldest makes room",
              false);
    }
  }
  clients.add(c);
  c->start();
  if (refused) {
    session->counters.clients_rejected += 1;
    c->fail(protocol::error_code::forbidden, "no token is configured: only loopback clients are accepted");
  } else {
    log->info("{}: connected", c->who());
  }
}

void server::impl::schedule_sweep() {
  sweep_timer.expires_after(k_sweep_interval);
  sweep_timer.async_wait([w = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;
    if (auto s = w.lock()) {
      s->sweep();
      s->schedule_sweep();
    }
  });
}

void server::impl::sweep() {
  const auto now = clock_type::now();
  session->sweep(now);
  clients.sweep(now, cfg.delivery, *log, session->counters.clients_dropped_slow);
  maybe_finish_shutdown();
}

void server::impl::maybe_finish_shutdown() {
  if (!stopping || !shutdown_done) return;
  if (!clients.drained() && clock_type::now() < shutdown_deadline) return;
  clients.stop_all();
  session->close_spool();
  boost::system::error_code ec;
  acceptor.close(ec);
  if (metrics) metrics->stop();
  auto done = std::move(shutdown_done);
  shutdown_done = nullptr;
  // Let the ERRORs go out, then report.
  auto t = std::make_shared<asio::steady_timer>(io, std::chrono::milliseconds(50));
  t->async_wait([t, done, self = shared_from_this()](const boost::system::error_code&) {
    self->sweep_timer.cancel();
    self->clients.close_all("shutdown");
    done();
  });
}

// ---- public face --------------------------------------------------------------------------

server::server(asio::io_context& io, const config& c, std::vector<std::uint8_t> token, std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_shared<impl>(io, c, std::move(token), std::move(log))) {}

server::~server() {
  impl_->bridge->close();
  boost::system::error_code ec;
  impl_->acceptor.close(ec);
  if (impl_->metrics) impl_->metrics->stop();
  impl_->sweep_timer.cancel();
  impl_->clients.abandon_all();
}

void server::start() { impl_->start(); }
std::uint16_t server::port() const { return impl_->acceptor.local_endpoint().port(); }
std::uint16_t server::metrics_port() const { return impl_->metrics ? impl_->metrics->port() : 0; }
drivers::frame_sink& server::sink() { return *impl_->bridge; }

void server::attach(const drivers::frame_source& source) {
  impl_->source = &source;
  impl_->bridge->attach(source, impl_->cfg.source);
}

void server::shutdown(std::function<void()> done, std::chrono::milliseconds drain) {
  auto& s = *impl_;
  if (s.stopping) return;
  s.stopping = true;
  s.session->stop();
  s.bridge->close();
  s.log->info("stopping: END to {} clients", s.clients.size());
  s.session->end_session(protocol::end_reason::shutdown);
  s.shutdown_done = std::move(done);
  s.shutdown_deadline = clock_type::now() + drain;
  s.maybe_finish_shutdown();
}

void server::on_source_finished(std::function<void()> f) { impl_->session->on_finished = std::move(f); }

std::string server::status_line() const {
  const auto& s = *impl_;
  std::ostringstream o;
  boost::system::error_code ec;
  const auto ep = s.acceptor.local_endpoint(ec);
  if (!ec) o << "listening on " << ep.address().to_string() << ":" << ep.port() << "; ";
  o << s.session->source_state() << "; " << s.clients.size() << " clients";
  if (const auto* p = s.session->pipeline()) {
    const auto& c = p->counters();
    o << "; " << c.frames_in << " frames, payload ratio ";
    o.precision(3);
    o << c.payload_ratio() << ", dropped " << c.frames_dropped;
  }
  if (const auto* sp = s.session->spool_file()) {
    // A failure stays in the status after the spool recovers: STATUS= is sampled every few
    // seconds, and a disk that was full for less than that must still be visible in it.
    const auto& st = sp->status();
    o << "; spool " << (st.healthy ? "ok" : "FAILING: " + st.last_error);
    if (st.healthy && st.records_lost > 0) o << " (" << st.records_lost << " records lost earlier: " << st.last_error << ")";
  }
  return o.str();
}

server_totals server::totals() const {
  return impl_->with_sources([](const counter_sources& s) { return render_totals(s); });
}

std::string server::metrics_text() const { return impl_->metrics_text(); }

}  // namespace knotstream::daemon
