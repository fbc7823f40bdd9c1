#include "knotstream/daemon/server.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include "knotstream/daemon/auth.hpp"
#include "knotstream/daemon/delivery.hpp"
#include "knotstream/daemon/glob.hpp"
#include "knotstream/daemon/latency_histogram.hpp"
#include "knotstream/daemon/retention_log.hpp"
#include "knotstream/daemon/sources.hpp"
#include "knotstream/daemon/spool.hpp"
#include "knotstream/session/session_pipeline.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/handshake.hpp"
#include "knotstream/protocol/stream_decoder.hpp"

namespace knotstream::daemon {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

constexpr std::uint32_t k_client_max_body = 65536;          // docs/protocol.md §3.3
constexpr std::uint64_t k_control_queue_limit = 1u << 20;   // PONG/STATS a client has not read
constexpr auto k_heartbeat_interval = std::chrono::seconds(1);
constexpr std::uint64_t k_write_now_max_bytes = 64u << 10;  // a client further behind: the writer
constexpr auto k_sweep_interval = std::chrono::milliseconds(200);
constexpr auto k_closing_grace = std::chrono::seconds(2);
constexpr std::int64_t k_max_frames_in_flight = 8192;       // device frames waiting for the loop
constexpr std::int64_t k_throttle_frames = 64;              // replay: wait beyond this
constexpr std::size_t k_max_early_frames = 4096;            // frames before the device said what it is

std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(clock_type::now().time_since_epoch()).count();
}
std::int64_t utc_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

shared_bytes encode_shared(const protocol::message& m) {
  auto r = protocol::encode_record(m);
  if (!r) return nullptr;
  return std::make_shared<const std::vector<std::uint8_t>>(std::move(*r));
}

std::string hex(std::span<const std::uint8_t> b) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (auto x : b) {
    s += digits[x >> 4];
    s += digits[x & 15];
  }
  return s;
}

const char* role_name(protocol::role r) {
  switch (r) {
    case protocol::role::viewer: return "viewer";
    case protocol::role::recorder: return "recorder";
    case protocol::role::control: return "control";
  }
  return "?";
}

}  // namespace

struct connection;

struct server::impl : std::enable_shared_from_this<server::impl> {
  asio::io_context& io;
  config cfg;
  std::vector<std::uint8_t> token;
  std::shared_ptr<spdlog::logger> log;

  tcp::acceptor acceptor;
  tcp::acceptor metrics_acceptor;
  asio::steady_timer sweep_timer;
  protocol::session_id session{};
  retention_log retention;
  std::optional<session::session_pipeline> pipeline;
  std::unique_ptr<spool> spool_;
  bool spool_reported_unhealthy = false;
  clock_type::time_point last_flush = clock_type::now();
  std::map<std::uint64_t, std::shared_ptr<connection>> clients;
  std::uint64_t next_client_id = 1;
  std::vector<logged_record> scratch;
  // The daemon's own share of a frame's latency, for STATS and metrics: from the frame's arrival
  // (the source's host stamp) to its records in the log, for frames that made records; and from
  // a record's logging to the end of its write to a client's socket (retention, not spool).
  latency_histogram processing;
  latency_histogram delivery;
  server_totals counters;
  std::uint64_t bytes_out_total = 0;
  bool stopping = false;
  bool session_ended = false;
  std::function<void()> source_finished_cb;
  std::function<void()> shutdown_done;
  clock_type::time_point shutdown_deadline{};
  std::string source_state = "waiting for the source";
  const drivers::frame_source* source = nullptr;  // attach(): its counters go into STATS and metrics
  [[nodiscard]] drivers::source_stats source_stats() const { return source ? source->stats() : drivers::source_stats{}; }

  // Frame hand-over from the source thread: drivers::frame_sink calls become posts to the loop.
  struct sink_impl final : drivers::frame_sink {
    std::weak_ptr<impl> owner;
    asio::io_context& io;
    // Set by attach() before the source starts; read on the source's thread.
    const drivers::frame_source* source = nullptr;
    bool replay = false;   // a replay that played to its end reports "disconnected": the end
    bool loop = false;     // a looping replay never ends by itself
    bool unpaced = false;  // an unpaced replay may be held back (throttled); a device never is
    std::string replay_name;
    std::atomic<std::int64_t> in_flight{0};
    std::atomic<bool> closed{false};
    // Source-thread state: a host overflow range not yet announced.
    std::optional<std::pair<std::uint64_t, std::uint64_t>> overflow;

    explicit sink_impl(asio::io_context& i) : io(i) {}
    template <class F>
    void post(F f) {
      asio::post(io, [w = owner, f = std::move(f)]() mutable {
        if (auto s = w.lock()) f(*s);
      });
    }
    // Source-thread state: has this connection been announced to the loop? A device streams as
    // soon as it acknowledges "start", so its first frames can come before its connected event
    // (and, the first time, before it can say what it is): those wait here, in order, and follow
    // the announcement.
    bool announced = false;
    std::vector<frame> early;

    // Reads the source's identity (on the source's thread, right after the source set it) and
    // tells the loop; false when the source cannot say what it is.
    bool announce(const std::string& what) {
      auto id = source != nullptr ? identity_of(*source) : std::nullopt;
      if (!id) return false;
      if (replay) id->device_serial = replay_name;
      post([id = std::move(*id), what](impl& s) { s.source_connected(id, what); });
      announced = true;
      for (auto& f : early) hand_over(std::move(f));
      early.clear();
      return true;
    }

    void hand_over(frame&& f) {
      in_flight.fetch_add(1);
      post([this, f = std::move(f)](impl& s) mutable {
        in_flight.fetch_sub(1);
        s.source_frame(f);
      });
    }

    void on_frame(frame&& f) override {
      if (closed.load()) return;
      if (!announced && !announce(source != nullptr ? source->describe() : std::string("source"))) {
        if (early.size() < k_max_early_frames) early.push_back(std::move(f));
        else post([c = f.counter](impl& s) { s.source_dropped(c, c + 1, protocol::drop_reason::host_overflow); });
        return;
      }
      if (unpaced) {
        // "As fast as the sink takes frames": this sink takes them as fast as the loop encodes.
        while (in_flight.load() > k_throttle_frames && !closed.load()) std::this_thread::sleep_for(std::chrono::microseconds(200));
      } else if (in_flight.load() > k_max_frames_in_flight) {
        // The loop is behind a device: drop rather than queue without bound, and say so (DROP).
        if (!overflow) overflow = std::pair{f.counter, f.counter + 1};
        else overflow->second = f.counter + 1;
        return;
      }
      if (overflow) {
        auto r = *overflow;
        overflow.reset();
        post([r](impl& s) { s.source_dropped(r.first, r.second, protocol::drop_reason::host_overflow); });
      }
      hand_over(std::move(f));
    }
    void on_event(const drivers::source_event& e) override {
      switch (e.kind) {
        case drivers::source_event_kind::connected:
          if (!announced && !announce(e.message)) {
            post([m = e.message](impl& s) { s.source_error("the source connected without saying what it is: " + m); });
          }
          return;
        case drivers::source_event_kind::disconnected:
          announced = false;
          if (replay && !loop && source != nullptr && replay_finished(*source)) {
            post([m = e.message](impl& s) { s.source_finished(m); });
          } else {
            post([m = e.message](impl& s) { s.source_disconnected(m); });
          }
          return;
        case drivers::source_event_kind::dropped:
          post([b = e.first, n = e.count](impl& s) { s.source_dropped(b, b + n, protocol::drop_reason::device_reported); });
          return;
        case drivers::source_event_kind::error:
          post([m = e.message](impl& s) { s.source_error(m); });
          return;
      }
    }
  };
  std::shared_ptr<sink_impl> sink;

  impl(asio::io_context& i, const config& c, std::vector<std::uint8_t> t, std::shared_ptr<spdlog::logger> l)
      : io(i), cfg(c), token(std::move(t)), log(std::move(l)), acceptor(i), metrics_acceptor(i), sweep_timer(i),
        retention(c.delivery.retention, c.delivery.retention_max_bytes),
        sink(std::make_shared<sink_impl>(i)) {
    random_bytes(session);
    if (!cfg.spool.directory.empty()) {
      spool_ = std::make_unique<spool>(cfg.spool.directory, cfg.spool.rotate_bytes, cfg.spool.rotate_interval,
                                       "session-" + hex(std::span(session).first(8)));
    }
  }

  // ---- session ----------------------------------------------------------------------------
  /// Log the records made (`arrival_ns`: the host time of the frame that made them, for the
  /// processing histogram; 0: none) and hand them to every client waiting for records.
  void publish(std::int64_t arrival_ns = 0) {
    // Most frames produce no record (a batch closes every max_latency): waking every writer then
    // would cost a coroutine resumption per client per frame for nothing (32 000/s at 1 kHz × 32).
    if (scratch.empty()) return;
    const auto now = clock_type::now();
    for (auto& r : scratch) {
      if (spool_) spool_->append(r, now);
      retention.append(std::move(r), now);
    }
    counters.records += scratch.size();
    scratch.clear();
    if (arrival_ns > 0) processing.add_ns(mono_ns() - arrival_ns);
    wake_all();
  }

  void source_connected(const session::source_identity& id, const std::string& what) {
    source_state = "source connected: " + what;
    log->info("{}", source_state);
    if (stopping || session_ended) return;
    if (!pipeline) {
      session::pipeline_config pc = pipeline_config_for(cfg.codec);
      pc.session = session;
      auto p = session::session_pipeline::create(pc, id);
      if (!p) {
        log->error("cannot start a session for this source: {}", p.err().message);
        return;
      }
      pipeline.emplace(std::move(*p));
      log->info("session {} started: error bound {} mm, max latency {} ms", hex(session),
                cfg.codec.error_bound_mm, cfg.codec.max_latency.count());
      return;
    }
    if (id.labels != pipeline->identity().labels) {
      log->warn("the source reconnected with other markers ({} instead of {}); frames that do not match the "
                "session are ignored", id.labels.size(), pipeline->identity().labels.size());
    }
    pipeline->device_event(protocol::device_event_kind::connected, "connected: " + id.device_model + " " + id.device_serial, scratch);
    publish();
  }

  void source_frame(const frame& f) {
    if (!pipeline || pipeline->finished()) return;
    const auto before = pipeline->counters().frames_dropped;
    pipeline->push(f, utc_ns(), scratch);
    if (pipeline->counters().frames_dropped != before) {
      log->warn("device frames lost: {} so far", pipeline->counters().frames_dropped);
    }
    publish(f.host_time_ns);
  }

  void source_dropped(std::uint64_t b, std::uint64_t e, protocol::drop_reason reason) {
    if (reason == protocol::drop_reason::host_overflow) {
      counters.host_overflow_frames += e - b;
      log->warn("host overflow: frames {}..{} dropped before encoding (the daemon's loop is too slow)", b, e);
    } else {
      log->warn("device reports frames {}..{} lost", b, e);
    }
    if (!pipeline || pipeline->finished()) return;
    pipeline->dropped(b, e, reason, scratch);
    publish();
  }

  void source_disconnected(const std::string& why) {
    source_state = "source disconnected: " + why;
    log->warn("{}", source_state);
    if (!pipeline || pipeline->finished()) return;
    pipeline->device_event(protocol::device_event_kind::disconnected, why, scratch);
    publish();
  }

  void source_error(const std::string& what) {
    log->error("source: {}", what);
    if (!pipeline || pipeline->finished()) return;
    pipeline->device_event(protocol::device_event_kind::error, what, scratch);
    publish();
  }

  void source_finished(const std::string& why) {
    source_state = "source ended: " + why;
    log->info("the source ended: {}", why);
    end_session(protocol::end_reason::source_ended);
    if (source_finished_cb) source_finished_cb();
  }

  void end_session(protocol::end_reason reason) {
    if (session_ended) return;
    session_ended = true;
    if (pipeline && !pipeline->finished()) {
      pipeline->finish(reason, scratch);
      publish();
      const auto& c = pipeline->counters();
      log->info("session ended: {} frames, {} dropped, {} knots in {} KNOTS records, {} payload bytes, "
                "{} record bytes, ratio {:.2f}",
                c.frames_in, c.frames_dropped, c.knots, c.knot_records, c.payload_bytes, c.record_bytes,
                c.compression_ratio());
    }
    if (spool_) spool_->flush();
  }

  void wake_all();

  // ---- network ----------------------------------------------------------------------------
  void start() {
    const auto bind = [&](tcp::acceptor& a, const std::string& address, std::uint16_t port, const char* what) {
      boost::system::error_code ec;
      const auto addr = asio::ip::make_address(address, ec);
      if (ec) throw std::runtime_error(std::string(what) + ": '" + address + "' is not an IP address");
      tcp::endpoint ep(addr, port);
      a.open(ep.protocol(), ec);
      if (!ec) a.set_option(tcp::acceptor::reuse_address(true), ec);
      if (!ec) a.bind(ep, ec);
      if (!ec) a.listen(asio::socket_base::max_listen_connections, ec);
      if (ec) throw std::runtime_error(std::string(what) + ": cannot listen on " + address + ":" + std::to_string(port) + ": " + ec.message());
    };
    bind(acceptor, cfg.listen.address, cfg.listen.port, "listen");
    log->info("listening on {}:{}{}", cfg.listen.address, acceptor.local_endpoint().port(),
              token.empty() ? " (no token: loopback clients only)" : " (token authentication)");
    asio::co_spawn(io, accept_loop(shared_from_this()), asio::detached);
    if (cfg.listen.metrics_port != 0 || cfg.listen.metrics_enabled) {
      bind(metrics_acceptor, cfg.listen.metrics_address, cfg.listen.metrics_port, "listen.metrics_port");
      log->info("Prometheus metrics on http://{}:{}/metrics", cfg.listen.metrics_address, metrics_acceptor.local_endpoint().port());
      asio::co_spawn(io, metrics_loop(shared_from_this()), asio::detached);
    }
    schedule_sweep();
  }

  static asio::awaitable<void> accept_loop(std::shared_ptr<impl> self);
  static asio::awaitable<void> metrics_loop(std::shared_ptr<impl> self);
  static asio::awaitable<void> serve_metrics(std::shared_ptr<impl> self, tcp::socket s);

  void schedule_sweep() {
    sweep_timer.expires_after(k_sweep_interval);
    sweep_timer.async_wait([w = weak_from_this()](const boost::system::error_code& ec) {
      if (ec) return;
      if (auto s = w.lock()) {
        s->sweep();
        s->schedule_sweep();
      }
    });
  }
  void sweep();
  void remove(std::uint64_t id) { clients.erase(id); }
  void maybe_finish_shutdown();

  protocol::stats build_stats(const connection* c) const;
  std::string metrics() const;
};

// ---- one client ---------------------------------------------------------------------------

struct connection : std::enable_shared_from_this<connection> {
  enum class state : std::uint8_t { handshake, welcomed, subscribed, closing, closed };

  server::impl& srv;
  tcp::socket sock;
  asio::steady_timer wake;
  std::uint64_t id;
  std::string peer;
  state st = state::handshake;
  clock_type::time_point accepted_at = clock_type::now();
  clock_type::time_point write_started{};
  clock_type::time_point last_write = clock_type::now();
  clock_type::time_point closing_since{};
  bool writing = false;
  std::uint64_t inflight = 0;
  std::deque<shared_bytes> control;
  std::uint64_t control_bytes = 0;
  std::optional<delivery_cursor> cursor;
  protocol::challenge chal;
  protocol::role client_role = protocol::role::viewer;
  std::string name;
  std::uint64_t heartbeat_counter = 0;
  std::uint64_t bytes_out = 0;
  std::uint64_t spool_records = 0;
  clock_type::time_point oldest_in_write{};  // logged_at of the first retained record being written
  // What write_now could not write at once (the rest of records already begun on the wire): the
  // writer sends it before anything else. carry_offset: bytes of carry[0] already written.
  std::vector<shared_bytes> carry;
  std::size_t carry_offset = 0;
  std::vector<shared_bytes> now_hold;  // write_now's scratch
  protocol::stream_decoder decoder{protocol::decoder_options{true, k_client_max_body, false}};

  connection(server::impl& s, tcp::socket so, std::uint64_t i)
      : srv(s), sock(std::move(so)), wake(s.io, clock_type::time_point::max()), id(i) {
    boost::system::error_code ec;
    auto ep = sock.remote_endpoint(ec);
    peer = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  [[nodiscard]] std::string who() const {
    return "client " + std::to_string(id) + " (" + peer + (name.empty() ? "" : ", " + name) + ")";
  }

  void queue_control(const protocol::message& m) {
    auto b = encode_shared(m);
    if (!b) return;
    control_bytes += b->size();
    control.push_back(std::move(b));
    if (control_bytes > k_control_queue_limit && st != state::closing) {
      close_now("its replies piled up unread");
      return;
    }
    wake.cancel();
  }

  /// Send ERROR and close (after the ERROR is written, or the closing grace).
  void fail(protocol::error_code code, const std::string& message, bool warn = true) {
    if (st == state::closing || st == state::closed) return;
    if (warn) srv.log->warn("{}: {} ({})", who(), message, static_cast<int>(code));
    else srv.log->info("{}: {}", who(), message);
    protocol::error_record e;
    e.code = static_cast<std::uint16_t>(code);
    e.message = message.substr(0, protocol::k_max_text_length);
    queue_control(e);
    st = state::closing;
    closing_since = clock_type::now();
    wake.cancel();
  }

  void close_now(const std::string& why) {
    if (st == state::closed) return;
    srv.log->info("{}: closed: {}", who(), why);
    st = state::closed;
    boost::system::error_code ec;
    sock.shutdown(tcp::socket::shutdown_both, ec);
    sock.close(ec);
    wake.cancel();
    srv.remove(id);
  }

  void start() {
    auto self = shared_from_this();
    std::vector<std::uint8_t> hello_bytes;
    protocol::encode_preamble(hello_bytes);
    chal.min_version = 1;
    chal.max_version = protocol::k_protocol_version;
    chal.session = srv.session;
    random_bytes(chal.server_nonce);
    chal.auth_required = !srv.token.empty();
    chal.server_name = "knotstreamd";
    (void)protocol::encode(chal, hello_bytes);
    control.push_back(std::make_shared<const std::vector<std::uint8_t>>(std::move(hello_bytes)));
    asio::co_spawn(srv.io, writer(self), asio::detached);
    asio::co_spawn(srv.io, reader(self), asio::detached);
  }

  void fill(std::vector<shared_bytes>& hold, std::uint64_t& n) {
    const std::uint64_t limit = srv.cfg.delivery.client_queue_bytes;
    const std::uint64_t batch_max = std::min<std::uint64_t>(limit, 256u << 10);
    while (n < batch_max) {
      auto a = cursor->next(srv.retention, n, limit);
      if (auto* r = std::get_if<send_record>(&a)) {
        if (r->record == nullptr) break;
        if (oldest_in_write == clock_type::time_point{}) oldest_in_write = r->record->logged_at;
        hold.push_back(r->record->bytes);
        n += r->record->size();
        cursor->done(*r);
        continue;
      }
      if (auto* s = std::get_if<send_skip>(&a)) {
        protocol::skip k;
        k.seq_begin = s->seq_begin;
        k.seq_end = s->seq_end;
        k.reason = static_cast<protocol::skip_reason>(s->cause);
        if (s->cause != skip_cause::late_join) {
          srv.log->debug("{}: SKIP records {}..{} ({})", who(), s->seq_begin, s->seq_end,
                         s->cause == skip_cause::expired ? "expired" : "live policy");
        }
        auto b = encode_shared(k);
        if (b) {
          n += b->size();
          hold.push_back(std::move(b));
        }
        cursor->done(*s);
        continue;
      }
      if (auto* sp = std::get_if<read_spool>(&a)) {
        if (srv.spool_ && srv.spool_->holds(sp->seq)) {
          auto buf = std::make_shared<std::vector<std::uint8_t>>();
          const auto next = srv.spool_->read(sp->seq, batch_max - std::min(batch_max, n), *buf);
          if (next > sp->seq) {
            spool_records += next - sp->seq;
            cursor->served_from_spool(next, buf->size());
            n += buf->size();
            hold.push_back(std::move(buf));
            continue;
          }
        }
        auto s = cursor->expire(srv.retention);
        srv.log->warn("{}: records {}..{} are no longer available (behind retention{}): SKIP", who(),
                      s.seq_begin, s.seq_end, srv.spool_ ? " and the spool" : ", no spool");
        protocol::skip k{s.seq_begin, s.seq_end, protocol::skip_reason::expired};
        if (auto b = encode_shared(k)) {
          n += b->size();
          hold.push_back(std::move(b));
        }
        cursor->done(s);
        continue;
      }
      break;  // wait
    }
  }

  /// The fast path of a new record for a client that is waiting for one (subscribed, nothing
  /// being written or queued): its records straight onto the socket, without waking the writer.
  /// True when that wrote everything there was; false when the writer must take over (the
  /// socket's buffer is full, or the client is behind or has something else to send), with what
  /// was not written in `carry`. Never blocks (the socket is non-blocking) and never closes: a
  /// failed write is left for the writer to meet and report.
  bool write_now() {
    if (st != state::subscribed || writing || !cursor || !control.empty() || !carry.empty()) return false;
    if (cursor->lag_bytes(srv.retention) > k_write_now_max_bytes) return false;
    now_hold.clear();
    oldest_in_write = {};
    std::uint64_t n = 0;
    fill(now_hold, n);
    if (now_hold.empty()) return true;
    std::array<asio::const_buffer, 16> bufs;
    const std::size_t nb = std::min(now_hold.size(), bufs.size());
    for (std::size_t i = 0; i < nb; ++i) bufs[i] = asio::buffer(*now_hold[i]);
    boost::system::error_code ec;
    const std::size_t written = sock.write_some(std::span(bufs.data(), nb), ec);
    const std::size_t w = ec ? 0 : written;
    bytes_out += w;
    srv.bytes_out_total += w;
    if (w == n) {
      last_write = clock_type::now();
      if (oldest_in_write != clock_type::time_point{}) {
        srv.delivery.add_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(last_write - oldest_in_write).count());
      }
      return true;
    }
    // The rest goes to the writer, from the first buffer not wholly written.
    std::size_t i = 0, left = w;
    while (left >= now_hold[i]->size()) left -= now_hold[i++]->size();
    carry.assign(std::make_move_iterator(now_hold.begin() + std::ptrdiff_t(i)),
                 std::make_move_iterator(now_hold.end()));
    carry_offset = left;
    inflight = n - w;
    return false;
  }

  static asio::awaitable<void> writer(std::shared_ptr<connection> self) {
    auto& c = *self;
    std::vector<shared_bytes> hold;
    std::vector<asio::const_buffer> bufs;
    while (c.st != state::closed) {
      hold.clear();
      bufs.clear();
      std::uint64_t n = 0;
      std::size_t skip = 0;
      if (!c.carry.empty()) {  // write_now's unwritten rest first: it continues a record
        hold.swap(c.carry);
        skip = c.carry_offset;
        c.carry_offset = 0;
        for (const auto& h : hold) n += h->size();
        n -= skip;
      } else {
        c.oldest_in_write = {};
        while (!c.control.empty()) {
          n += c.control.front()->size();
          hold.push_back(std::move(c.control.front()));
          c.control.pop_front();
        }
        c.control_bytes = 0;
        if (c.st == state::subscribed && c.cursor) c.fill(hold, n);
      }
      if (hold.empty()) {
        if (c.st == state::closing) break;
        c.wake.expires_at(clock_type::time_point::max());
        (void)co_await c.wake.async_wait(use_tuple);
        continue;
      }
      for (const auto& h : hold) bufs.emplace_back(asio::buffer(*h) + (bufs.empty() ? skip : 0));
      c.writing = true;
      c.write_started = clock_type::now();
      c.inflight = n;
      auto [ec, written] = co_await asio::async_write(c.sock, bufs, use_tuple);
      c.writing = false;
      c.inflight = 0;
      c.last_write = clock_type::now();
      if (!ec && c.oldest_in_write != clock_type::time_point{}) {
        c.srv.delivery.add_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(c.last_write - c.oldest_in_write).count());
      }
      c.bytes_out += written;
      c.srv.bytes_out_total += written;
      if (ec) {
        c.close_now("write failed: " + ec.message());
        co_return;
      }
    }
    c.close_now(c.st == state::closing ? "after ERROR or END" : "closed");
  }

  static asio::awaitable<void> reader(std::shared_ptr<connection> self) {
    auto& c = *self;
    std::array<std::uint8_t, 4096> buf{};
    std::vector<protocol::record> records;
    while (c.st != state::closed && c.st != state::closing) {
      auto [ec, n] = co_await c.sock.async_read_some(asio::buffer(buf), use_tuple);
      if (ec) {
        if (c.st != state::closed && c.st != state::closing) {
          if (ec == asio::error::eof) c.close_now("the client disconnected");
          else c.close_now("read failed: " + ec.message());
        }
        co_return;
      }
      records.clear();
      auto r = c.decoder.feed(std::span(buf.data(), n), records);
      for (auto& rec : records) {
        c.handle(rec);
        if (c.st == state::closing || c.st == state::closed) co_return;
      }
      if (r.status == protocol::decode_status::error) {
        const auto& f = *r.failure;
        const bool preamble = f.offset != error::k_no_offset && f.offset < protocol::k_preamble_size;
        c.fail(preamble ? protocol::error_code::unsupported_version : protocol::error_code::malformed,
               "malformed input: " + f.describe());
        co_return;
      }
    }
  }

  void handle(const protocol::record& rec) {
    using namespace protocol;
    const auto& m = rec.body;
    if (std::holds_alternative<error_record>(m)) {
      const auto& e = std::get<error_record>(m);
      close_now("the client sent ERROR " + std::to_string(e.code) + ": " + e.message);
      return;
    }
    if (st == state::handshake) {
      if (const auto* h = std::get_if<hello>(&m)) on_hello(*h);
      else fail(error_code::unexpected_record, std::string("expected HELLO, got ") + to_string(type_of(m)));
      return;
    }
    if (const auto* p = std::get_if<ping>(&m)) {
      pong q;
      q.id = p->id;
      q.origin_ns = p->origin_ns;
      q.receive_ns = mono_ns();
      q.transmit_ns = mono_ns();
      queue_control(q);
      return;
    }
    if (const auto* h = std::get_if<heartbeat>(&m)) {
      if (!h->reply) queue_control(heartbeat{h->counter, true});
      return;
    }
    if (std::holds_alternative<stats_request>(m)) {
      queue_control(srv.build_stats(this));
      return;
    }
    if (std::holds_alternative<unknown_record>(m)) return;  // skipped by length (spec §3.4)
    if (std::holds_alternative<sync_request>(m)) {
      if (srv.pipeline) srv.pipeline->request_sync();
      return;
    }
    if (st == state::welcomed) {
      if (const auto* s = std::get_if<subscribe>(&m)) {
        on_subscribe(s->delivery_class, s->patterns, nullptr);
        return;
      }
      if (const auto* r = std::get_if<resume>(&m)) {
        on_subscribe(r->delivery_class, r->patterns, r);
        return;
      }
    }
    fail(error_code::unexpected_record, std::string("unexpected ") + to_string(type_of(m)));
  }

  void on_hello(const protocol::hello& h) {
    using namespace protocol;
    name = h.client_name;
    client_role = h.client_role;
    auto v = negotiate_version(h.min_version, h.max_version, chal.min_version, chal.max_version);
    if (!v) {
      fail(error_code::unsupported_version, "no common protocol version (client " + std::to_string(h.min_version) +
                                                "-" + std::to_string(h.max_version) + ", server 1-" +
                                                std::to_string(k_protocol_version) + ")");
      return;
    }
    welcome w;
    w.version = *v;
    w.capabilities = h.capabilities & k_cap_all;
    w.session = srv.session;
    w.descriptor_epoch = srv.pipeline && srv.pipeline->started() ? 1 : 0;
    w.server_monotonic_ns = mono_ns();
    w.server_utc_ns = utc_ns();
    if (!srv.token.empty()) {
      const auto expected = client_proof(srv.token, chal, h.client_nonce, h.client_role, h.client_name);
      if (h.proof.size() != k_proof_size || !proofs_equal(expected, h.proof)) {
        fail(error_code::auth_failed, h.proof.empty() ? "authentication required: no proof" : "authentication failed: wrong proof");
        return;
      }
      w.proof = server_proof(srv.token, chal, h.client_nonce, h.client_role);
    }
    queue_control(w);
    st = state::welcomed;
    srv.log->info("{}: welcome, role {}", who(), role_name(client_role));
  }

  void on_subscribe(protocol::delivery cls, const std::vector<std::string>& patterns, const protocol::resume* r) {
    using namespace protocol;
    if (cls == delivery::record && client_role == role::viewer) {
      fail(error_code::forbidden, "role viewer may not subscribe as record (use live, or role recorder)");
      return;
    }
    if (!patterns.empty() && srv.pipeline) {
      if (!any_label_matches(patterns, srv.pipeline->identity().labels)) {
        fail(error_code::bad_subscription, "no channel matches the subscription");
        return;
      }
    }
    const auto dc = cls == delivery::record ? delivery_class::record : delivery_class::live;
    if (r != nullptr && r->session == srv.session) {
      if (r->last_seq >= srv.retention.next_seq() && !(srv.retention.next_seq() == 0)) {
        fail(error_code::bad_subscription, "RESUME after seq " + std::to_string(r->last_seq) +
                                               ", which this session never sent");
        return;
      }
      if (srv.session_ended && r->last_seq + 1 == srv.retention.next_seq()) {
        // It has the END already: nothing will ever follow. Say so rather than leave it waiting.
        fail(error_code::bad_subscription, "RESUME after seq " + std::to_string(r->last_seq) +
                                               ": that was the END, the session is over",
             false);
        return;
      }
      cursor = delivery_cursor::resume(dc, r->last_seq, srv.retention);
      srv.log->info("{}: resume after seq {} as {}", who(), r->last_seq, cls == delivery::record ? "record" : "live");
    } else {
      cursor = delivery_cursor::join(dc, srv.retention);
      srv.log->info("{}: subscribe as {}{}", who(), cls == delivery::record ? "record" : "live",
                    r != nullptr ? " (resume of another session)" : "");
    }
    st = state::subscribed;
    wake.cancel();
  }

  /// Milliseconds the client is behind the newest record.
  [[nodiscard]] double lag_ms() const {
    if (!cursor) return 0;
    const auto* rec = srv.retention.find(cursor->next_seq());
    if (rec == nullptr) return 0;
    return std::chrono::duration<double, std::milli>(clock_type::now() - rec->logged_at).count();
  }
  [[nodiscard]] std::uint64_t queue_bytes() const {
    return inflight + (cursor ? cursor->lag_bytes(srv.retention) : 0);
  }
};

void server::impl::wake_all() {
  for (auto& [id, c] : clients) {
    if (c->st == connection::state::subscribed && !c->writing && !c->write_now()) c->wake.cancel();
  }
}

asio::awaitable<void> server::impl::accept_loop(std::shared_ptr<impl> self) {
  for (;;) {
    auto [ec, sock] = co_await self->acceptor.async_accept(use_tuple);
    if (ec) {
      if (ec == asio::error::operation_aborted || !self->acceptor.is_open()) co_return;
      self->log->warn("accept: {}", ec.message());
      continue;
    }
    if (self->stopping) continue;
    // The kernel's send buffer is bounded by the client's queue: otherwise megabytes would sit in
    // it, hiding a stalled client from the stall timeout and defeating a live client's latency.
    {
      boost::system::error_code e;
      const auto sndbuf = static_cast<int>(std::clamp<std::uint64_t>(self->cfg.delivery.client_queue_bytes, 16u << 10, 4u << 20));
      sock.set_option(asio::socket_base::send_buffer_size(sndbuf), e);
      sock.set_option(tcp::no_delay(true), e);
      sock.non_blocking(true, e);  // connection::write_now writes without blocking
    }
    auto c = std::make_shared<connection>(*self, std::move(sock), self->next_client_id++);
    boost::system::error_code e2;
    const auto remote = c->sock.remote_endpoint(e2);
    const bool loopback = !e2 && remote.address().is_loopback();
    self->clients.emplace(c->id, c);
    c->start();
    if (self->clients.size() > self->cfg.delivery.max_clients) {
      self->counters.clients_rejected += 1;
      c->fail(protocol::error_code::too_many_clients, "the client limit (" + std::to_string(self->cfg.delivery.max_clients) + ") is reached");
    } else if (self->token.empty() && !loopback) {
      self->counters.clients_rejected += 1;
      c->fail(protocol::error_code::forbidden, "no token is configured: only loopback clients are accepted");
    } else {
      self->log->info("{}: connected", c->who());
    }
  }
}

void server::impl::sweep() {
  const auto now = clock_type::now();
  retention.trim(now);
  if (spool_ && now - last_flush >= cfg.spool.flush_interval) {
    spool_->flush();
    last_flush = now;
  }
  if (spool_) {
    const auto& st = spool_->status();
    if (!st.healthy && !spool_reported_unhealthy) {
      log->error("spool: write failed ({}); {} records not on disk; capture continues, the spool retries at the next SYNC",
                 st.last_error, st.records_lost);
      spool_reported_unhealthy = true;
    } else if (st.healthy && spool_reported_unhealthy) {
      log->warn("spool: writing again to {}", st.current_file.string());
      spool_reported_unhealthy = false;
    }
  }
  std::vector<std::shared_ptr<connection>> all;
  for (auto& [id, c] : clients) all.push_back(c);
  for (auto& c : all) {
    using st = connection::state;
    if (c->st == st::closed) continue;
    if (c->st == st::closing) {
      if (now - c->closing_since > k_closing_grace) c->close_now("it did not take its ERROR");
      continue;
    }
    if ((c->st == st::handshake || c->st == st::welcomed) && now - c->accepted_at > cfg.delivery.handshake_timeout) {
      c->fail(protocol::error_code::timeout, "the handshake did not complete within " +
                                                 std::to_string(cfg.delivery.handshake_timeout.count()) + " s");
      continue;
    }
    if (c->writing && now - c->write_started > cfg.delivery.stall_timeout) {
      counters.clients_dropped_slow += 1;
      log->warn("{}: read nothing for {} s (stall timeout): disconnected", c->who(), cfg.delivery.stall_timeout.count());
      c->close_now("stall timeout");
      continue;
    }
    if (c->st == st::subscribed && !c->writing && now - c->last_write >= k_heartbeat_interval) {
      c->queue_control(protocol::heartbeat{++c->heartbeat_counter, false});
    }
  }
  maybe_finish_shutdown();
}

void server::impl::maybe_finish_shutdown() {
  if (!stopping || !shutdown_done) return;
  bool drained = true;
  for (auto& [id, c] : clients) {
    if (c->st == connection::state::subscribed &&
        (c->writing || !c->control.empty() || !c->carry.empty() || (c->cursor && c->cursor->next_seq() < retention.next_seq()))) {
      drained = false;
    }
  }
  if (!drained && clock_type::now() < shutdown_deadline) return;
  std::vector<std::shared_ptr<connection>> all;
  for (auto& [id, c] : clients) all.push_back(c);
  for (auto& c : all) {
    if (c->st == connection::state::subscribed && c->writing) c->close_now("shutdown (still writing)");
    else c->fail(protocol::error_code::shutting_down, "the server is stopping", false);
  }
  if (spool_) spool_->close();
  boost::system::error_code ec;
  acceptor.close(ec);
  metrics_acceptor.close(ec);
  auto done = std::move(shutdown_done);
  shutdown_done = nullptr;
  // Let the ERRORs go out, then report.
  auto t = std::make_shared<asio::steady_timer>(io, std::chrono::milliseconds(50));
  t->async_wait([t, done, self = shared_from_this()](const boost::system::error_code&) {
    self->sweep_timer.cancel();
    std::vector<std::shared_ptr<connection>> rest;
    for (auto& [id, c] : self->clients) rest.push_back(c);
    for (auto& c : rest) c->close_now("shutdown");
    done();
  });
}

protocol::stats server::impl::build_stats(const connection* c) const {
  protocol::stats s;
  const auto add = [&](std::string name, double v) {
    if (std::isnan(v)) v = 0;
    s.entries.push_back({std::move(name), v});
  };
  const session::session_counters none;
  const auto& pc = pipeline ? pipeline->counters() : none;
  const auto src = source_stats();
  add("frames_in", double(pc.frames_in));
  add("frames_dropped", double(pc.frames_dropped));
  // The driver's own counters (the packet decoder's), not an interpretation of its messages.
  add("crc_errors", double(src.stream.packets.crc_failures));
  add("device.frames_dropped", double(src.stream.frames_dropped));
  add("device.bytes_skipped", double(src.stream.packets.bytes_skipped));
  add("device.header_errors", double(src.stream.packets.header_errors));
  add("device.malformed_frames", double(src.stream.malformed_frames));
  add("device.connects", double(src.connects));
  add("device.disconnects", double(src.disconnects));
  add("device.errors", double(src.errors));
  add("host_overflow_frames", double(counters.host_overflow_frames));
  add("knots_out", double(pc.knots));
  add("knot_records", double(pc.knot_records));
  add("bytes_out", double(bytes_out_total));
  add("payload_bytes", double(pc.payload_bytes));
  add("compression_ratio", pc.compression_ratio());
  add("error_bound_mm", cfg.codec.error_bound_mm);
  add("max_error_mm", pc.max_error_mm);
  add("clients", double(clients.size()));
  add("session.records", double(retention.next_seq()));
  add("spool.healthy", spool_ ? (spool_->status().healthy ? 1.0 : 0.0) : 1.0);
  for (const auto& [name, h] : {std::pair{"processing", &processing}, std::pair{"delivery", &delivery}}) {
    add(std::string(name) + "_us_p50", h->quantile_us(0.5));
    add(std::string(name) + "_us_p99", h->quantile_us(0.99));
    add(std::string(name) + "_us_max", h->max_us());
  }
  if (c != nullptr) {
    add("client.queue_depth", double(c->queue_bytes()));
    add("client.lag_ms", c->lag_ms());
    add("client.skipped", c->cursor ? double(c->cursor->counters().records_skipped) : 0.0);
    add("client.bytes_out", double(c->bytes_out));
    add("client.latency_ms", c->lag_ms() + double(cfg.codec.max_latency.count()));
    add("client.next_seq", c->cursor ? double(c->cursor->next_seq()) : 0.0);
  }
  return s;
}

std::string server::impl::metrics() const {
  std::ostringstream o;
  const session::session_counters none;
  const auto& pc = pipeline ? pipeline->counters() : none;
  const auto src = source_stats();
  const auto metric = [&](const char* name, const char* type, const char* help, double v) {
    o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n' << name << ' ' << v << '\n';
  };
  metric("knotstream_frames_in_total", "counter", "Frames received from the source.", double(pc.frames_in));
  for (const auto& [name, help, h] :
       {std::tuple{"knotstream_processing_seconds", "Frame arrival to its records in the log (frames that made records).", &processing},
        std::tuple{"knotstream_delivery_seconds", "Record logged to written to a client socket.", &delivery}}) {
    o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " summary\n";
    for (const double q : {0.5, 0.99}) o << name << "{quantile=\"" << q << "\"} " << h->quantile_us(q) / 1e6 << '\n';
    o << name << "_count " << h->count() << '\n';
  }
  metric("knotstream_frames_dropped_total", "counter", "Session frames lost (DROP records).", double(pc.frames_dropped));
  metric("knotstream_host_overflow_frames_total", "counter", "Frames dropped because the daemon fell behind.", double(counters.host_overflow_frames));
  metric("knotstream_crc_errors_total", "counter", "Device packets with a good header and a bad CRC-32 (driver).",
         double(src.stream.packets.crc_failures));
  metric("knotstream_device_frames_dropped_total", "counter", "Frames the device's counter says never arrived (driver).",
         double(src.stream.frames_dropped));
  metric("knotstream_device_bytes_skipped_total", "counter", "Device bytes outside any packet (driver resync).",
         double(src.stream.packets.bytes_skipped));
  metric("knotstream_device_header_errors_total", "counter", "Device sync words with a bad header (driver).",
         double(src.stream.packets.header_errors));
  metric("knotstream_device_malformed_frames_total", "counter", "Device frame packets with a bad payload (driver).",
         double(src.stream.malformed_frames));
  metric("knotstream_device_connects_total", "counter", "Times the source connected.", double(src.connects));
  metric("knotstream_device_disconnects_total", "counter", "Times the source went away.", double(src.disconnects));
  metric("knotstream_device_errors_total", "counter", "Source errors reported.", double(src.errors));
  metric("knotstream_knots_out_total", "counter", "Knots emitted by the codec.", double(pc.knots));
  metric("knotstream_knot_records_total", "counter", "KNOTS records emitted.", double(pc.knot_records));
  metric("knotstream_payload_bytes_total", "counter", "Bytes of codec payload.", double(pc.payload_bytes));
  metric("knotstream_bytes_out_total", "counter", "Bytes written to clients.", double(bytes_out_total));
  metric("knotstream_compression_ratio", "gauge", "Raw float32 positions over codec payload bytes.", pc.compression_ratio());
  metric("knotstream_error_bound_mm", "gauge", "The configured error bound (ErrLim), mm.", cfg.codec.error_bound_mm);
  metric("knotstream_max_error_mm", "gauge", "Largest reconstruction error of any committed sample so far, mm (measured by the encoder with the decoder's arithmetic).",
         pc.max_error_mm);
  metric("knotstream_clients", "gauge", "Connected clients.", double(clients.size()));
  metric("knotstream_clients_dropped_slow_total", "counter", "Clients disconnected by the stall timeout.", double(counters.clients_dropped_slow));
  metric("knotstream_retention_bytes", "gauge", "Bytes held in the in-memory retention log.", double(retention.bytes()));
  if (spool_) {
    const auto& s = spool_->status();
    metric("knotstream_spool_healthy", "gauge", "1 while the spool writes, 0 after a write error (disk full).", s.healthy ? 1.0 : 0.0);
    metric("knotstream_spool_bytes_written_total", "counter", "Bytes written to the spool.", double(s.bytes_written));
    metric("knotstream_spool_write_errors_total", "counter", "Spool write errors.", double(s.write_errors));
    metric("knotstream_spool_records_lost_total", "counter", "Records that never reached the spool.", double(s.records_lost));
  }
  o << "# HELP knotstream_client_queue_bytes Bytes a client is behind the session.\n# TYPE knotstream_client_queue_bytes gauge\n";
  for (const auto& [id, c] : clients) o << "knotstream_client_queue_bytes{client=\"" << id << "\"} " << c->queue_bytes() << '\n';
  o << "# HELP knotstream_client_lag_seconds How old the next record a client gets is.\n# TYPE knotstream_client_lag_seconds gauge\n";
  for (const auto& [id, c] : clients) o << "knotstream_client_lag_seconds{client=\"" << id << "\"} " << c->lag_ms() / 1000.0 << '\n';
  o << "# HELP knotstream_client_skipped_records_total Records a client was told it skipped.\n# TYPE knotstream_client_skipped_records_total counter\n";
  for (const auto& [id, c] : clients) {
    o << "knotstream_client_skipped_records_total{client=\"" << id << "\"} "
      << (c->cursor ? c->cursor->counters().records_skipped : 0) << '\n';
  }
  return o.str();
}

asio::awaitable<void> server::impl::metrics_loop(std::shared_ptr<impl> self) {
  for (;;) {
    auto [ec, sock] = co_await self->metrics_acceptor.async_accept(use_tuple);
    if (ec) {
      if (ec == asio::error::operation_aborted || !self->metrics_acceptor.is_open()) co_return;
      continue;
    }
    asio::co_spawn(self->io, serve_metrics(self, std::move(sock)), asio::detached);
  }
}

asio::awaitable<void> server::impl::serve_metrics(std::shared_ptr<impl> self, tcp::socket s) {
  // A minimal HTTP/1.0 responder: bounded request, one response, close.
  asio::steady_timer deadline(self->io, std::chrono::seconds(5));
  deadline.async_wait([&s](const boost::system::error_code& ec) {
    if (!ec) {
      boost::system::error_code e;
      s.close(e);
    }
  });
  asio::streambuf req(8192);
  auto [ec, n] = co_await asio::async_read_until(s, req, "\r\n\r\n", use_tuple);
  deadline.cancel();
  if (ec) co_return;
  std::string line(asio::buffers_begin(req.data()), asio::buffers_begin(req.data()) + static_cast<std::ptrdiff_t>(std::min<std::size_t>(n, 256)));
  std::string body, status = "200 OK";
  if (line.rfind("GET /metrics", 0) == 0 || line.rfind("GET / ", 0) == 0) {
    body = self->metrics();
  } else {
    status = "404 Not Found";
    body = "try /metrics\n";
  }
  std::string resp = "HTTP/1.0 " + status + "\r\nContent-Type: text/plain; version=0.0.4; charset=utf-8\r\nContent-Length: " +
                     std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
  (void)co_await asio::async_write(s, asio::buffer(resp), use_tuple);
  boost::system::error_code e;
  s.shutdown(tcp::socket::shutdown_both, e);
}

// ---- public face --------------------------------------------------------------------------

server::server(asio::io_context& io, const config& c, std::vector<std::uint8_t> token, std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_shared<impl>(io, c, std::move(token), std::move(log))) {
  impl_->sink->owner = impl_;
}

server::~server() {
  impl_->sink->closed = true;
  boost::system::error_code ec;
  impl_->acceptor.close(ec);
  impl_->metrics_acceptor.close(ec);
  impl_->sweep_timer.cancel();
  std::vector<std::shared_ptr<connection>> all;
  for (auto& [id, c] : impl_->clients) all.push_back(c);
  for (auto& c : all) {
    c->st = connection::state::closed;
    c->sock.close(ec);
    c->wake.cancel();
  }
  impl_->clients.clear();
}

void server::start() { impl_->start(); }
std::uint16_t server::port() const { return impl_->acceptor.local_endpoint().port(); }
std::uint16_t server::metrics_port() const {
  boost::system::error_code ec;
  auto ep = impl_->metrics_acceptor.local_endpoint(ec);
  return ec ? 0 : ep.port();
}
drivers::frame_sink& server::sink() { return *impl_->sink; }

void server::attach(const drivers::frame_source& source) {
  auto& k = *impl_->sink;
  k.source = &source;
  impl_->source = &source;
  k.replay = impl_->cfg.source.kind == source_kind::replay;
  k.loop = impl_->cfg.source.replay_loop;
  k.unpaced = k.replay && !impl_->cfg.source.replay_paced;
  k.replay_name = impl_->cfg.source.replay_path.filename().string();
}

void server::shutdown(std::function<void()> done, std::chrono::milliseconds drain) {
  auto& s = *impl_;
  if (s.stopping) return;
  s.stopping = true;
  s.sink->closed = true;
  s.log->info("stopping: END to {} clients", s.clients.size());
  s.end_session(protocol::end_reason::shutdown);
  s.shutdown_done = std::move(done);
  s.shutdown_deadline = clock_type::now() + drain;
  s.maybe_finish_shutdown();
}

void server::on_source_finished(std::function<void()> f) { impl_->source_finished_cb = std::move(f); }

std::string server::status_line() const {
  const auto& s = *impl_;
  std::ostringstream o;
  boost::system::error_code ec;
  const auto ep = s.acceptor.local_endpoint(ec);
  if (!ec) o << "listening on " << ep.address().to_string() << ":" << ep.port() << "; ";
  o << s.source_state << "; " << s.clients.size() << " clients";
  if (s.pipeline) {
    const auto& c = s.pipeline->counters();
    o << "; " << c.frames_in << " frames, ratio ";
    o.precision(3);
    o << c.compression_ratio() << ", dropped " << c.frames_dropped;
  }
  if (s.spool_) {
    // A failure stays in the status after the spool recovers: STATUS= is sampled every few
    // seconds, and a disk that was full for less than that must still be visible in it.
    const auto& sp = s.spool_->status();
    o << "; spool " << (sp.healthy ? "ok" : "FAILING: " + sp.last_error);
    if (sp.healthy && sp.records_lost > 0)
      o << " (" << sp.records_lost << " records lost earlier: " << sp.last_error << ")";
  }
  return o.str();
}

server_totals server::totals() const {
  const auto& s = *impl_;
  server_totals t = s.counters;
  const auto src = s.source_stats();
  t.crc_errors = src.stream.packets.crc_failures;
  t.device_frames_dropped = src.stream.frames_dropped;
  t.bytes_skipped = src.stream.packets.bytes_skipped;
  t.source_connects = src.connects;
  t.source_disconnects = src.disconnects;
  if (s.pipeline) {
    t.frames_in = s.pipeline->counters().frames_in;
    t.frames_dropped = s.pipeline->counters().frames_dropped;
    t.knots = s.pipeline->counters().knots;
    t.max_error_mm = s.pipeline->counters().max_error_mm;
  }
  t.bytes_out = s.bytes_out_total;
  t.clients = s.clients.size();
  t.session_ended = s.session_ended;
  t.spool_healthy = !s.spool_ || s.spool_->status().healthy;
  return t;
}

std::string server::metrics_text() const { return impl_->metrics(); }

}  // namespace knotstream::daemon
