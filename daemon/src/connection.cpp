#include "connection.hpp"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/write.hpp>

#include <array>

#include "knotstream/daemon/auth.hpp"
#include "knotstream/daemon/peer_address.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "net.hpp"
#include "tcp_progress.hpp"

namespace knotstream::daemon {
namespace {

namespace asio = boost::asio;
using net::tcp;
using net::use_tuple;

constexpr std::uint32_t k_client_max_body = 65536;          // docs/protocol.md §3.3
constexpr std::uint64_t k_control_queue_limit = 1u << 20;   // PONG/STATS a client has not read
constexpr std::uint64_t k_write_now_max_bytes = 64u << 10;  // a client further behind: the writer

session::shared_bytes encode_shared(const protocol::message& m) {
  auto r = protocol::encode_record(m);
  if (!r) return nullptr;
  return std::make_shared<const std::vector<std::uint8_t>>(std::move(*r));
}

protocol::nonce fresh_nonce() {
  protocol::nonce n{};
  random_bytes(n);
  return n;
}

template <class... F>
struct overloaded : F... {
  using F::operator()...;
};
template <class... F>
overloaded(F...) -> overloaded<F...>;

}  // namespace

connection::connection(connection_env& env, tcp::socket s, std::uint64_t id)
    : env_(env), sock_(std::move(s)), wake_(env.io, clock_type::time_point::max()), id_(id),
      protocol_(env.session.id(), fresh_nonce(), env.token),
      decoder_(protocol::decoder_options{true, k_client_max_body, false}) {
  boost::system::error_code ec;
  auto ep = sock_.remote_endpoint(ec);
  peer_ = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  if (!ec) {
    const auto bytes = net::address_bytes(ep.address());
    const auto u = unmapped(bytes);
    address_.assign(u.begin(), u.end());
  }
}

std::string connection::who() const {
  const auto& name = protocol_.name();
  return "client " + std::to_string(id_) + " (" + peer_ + (name.empty() ? "" : ", " + name) + ")";
}

void connection::start() {
  auto self = shared_from_this();
  control_.push_back(std::make_shared<const std::vector<std::uint8_t>>(protocol_.greeting()));
  asio::co_spawn(env_.io, writer(self), asio::detached);
  asio::co_spawn(env_.io, reader(self), asio::detached);
}

session::shared_bytes connection::encode_for_client(const protocol::message& m, bool bare_sync) const {
  if (version_ < 2) return encode_shared(m);
  std::vector<std::uint8_t> b;
  if (!protocol::encode_compact_record(m, b, 0, bare_sync)) return nullptr;
  return std::make_shared<const std::vector<std::uint8_t>>(std::move(b));
}

session::shared_bytes connection::record_for_client(const session::logged_record& r) {
  if (version_ < 2) return r.bytes;
  switch (r.kind) {
    // The daemon's one DESCRIPTOR reaches a client once, when it joins or as its session starts:
    // it starts the client's session (whatever the client had before was reset at SUBSCRIBE).
    case session::record_kind::descriptor: step_.on_descriptor(true); break;
    case session::record_kind::sync:
      if (step_.sync_may_be_bare(r.seek_point) && r.compact_bare) return r.compact_bare;
      step_.on_sync(true);
      break;
    case session::record_kind::data: break;
  }
  if (r.compact) return r.compact;
  // Not made in version 2 by the pipeline: encode it now.
  protocol::record_decoder d(protocol::decoder_options{.expect_preamble = false, .validate_session = false});
  std::vector<protocol::record> one;
  (void)d.feed(*r.bytes, one);
  return one.size() == 1 ? encode_for_client(one[0].body) : nullptr;
}

// Version 1 records read from the spool, for this client: as they are, or (version 2) each
// re-framed as a version 2 record, a SYNC bare while the client is in step and not at a seek
// point (the spool does not mark seek points: a SYNC from the spool keeps its state).
void connection::append_spool_records(std::span<const std::uint8_t> v1, std::vector<session::shared_bytes>& hold,
                                      std::uint64_t& n) {
  if (version_ < 2) {
    n += v1.size();
    hold.push_back(std::make_shared<const std::vector<std::uint8_t>>(v1.begin(), v1.end()));
    return;
  }
  protocol::record_decoder d(protocol::decoder_options{.expect_preamble = false, .validate_session = false});
  std::vector<protocol::record> records;
  (void)d.feed(v1, records);
  auto out = std::make_shared<std::vector<std::uint8_t>>();
  for (const auto& r : records) {
    if (std::holds_alternative<protocol::descriptor>(r.body)) step_.on_descriptor(true);
    if (std::holds_alternative<protocol::sync>(r.body)) step_.on_sync(true);  // sent with its state
    (void)protocol::encode_compact_record(r.body, *out, r.flags);
  }
  n += out->size();
  hold.push_back(std::move(out));
}

void connection::queue_control(const protocol::message& m) {
  auto b = encode_for_client(m);
  if (!b) return;
  control_bytes_ += b->size();
  control_.push_back(std::move(b));
  if (control_bytes_ > k_control_queue_limit && link_ != link::closing) {
    close_now("its replies piled up unread");
    return;
  }
  wake_.cancel();
}

void connection::fail(protocol::error_code code, const std::string& message, bool warn) {
  if (link_ != link::open) return;
  if (warn) env_.log.warn("{}: {} ({})", who(), message, static_cast<int>(code));
  else env_.log.info("{}: {}", who(), message);
  protocol::error_record e;
  e.code = static_cast<std::uint16_t>(code);
  e.message = message.substr(0, protocol::k_max_text_length);
  queue_control(e);
  link_ = link::closing;
  protocol_.end();
  closing_since_ = clock_type::now();
  wake_.cancel();
}

void connection::close_now(const std::string& why) {
  if (link_ == link::closed) return;
  env_.log.info("{}: closed: {}", who(), why);
  link_ = link::closed;
  protocol_.end();
  boost::system::error_code ec;
  sock_.shutdown(tcp::socket::shutdown_both, ec);
  sock_.close(ec);
  wake_.cancel();
  env_.closed(id_);
}

void connection::abandon() {
  link_ = link::closed;
  boost::system::error_code ec;
  sock_.close(ec);
  wake_.cancel();
}

void connection::records_arrived() {
  if (subscribed() && !writing_ && !write_now()) wake_.cancel();
}

void connection::heartbeat() { queue_control(protocol::heartbeat{++heartbeat_counter_, false}); }

void connection::watch_delivery(clock_type::time_point now) {
  if (link_ != link::open) return;
  const bool holding = writing_ || !control_.empty() || !carry_.empty();
  if (const auto t = net::tcp_progress(sock_.native_handle())) {
    stall_.sample(now, t->outstanding + (holding ? 1 : 0), t->acknowledged);
  } else {
    // No counters from the kernel: a write that does not complete is the only sign left.
    stall_.sample(now, writing_ ? 1 : 0, bytes_out_);
  }
}

bool connection::drained() const {
  return !writing_ && control_.empty() && carry_.empty() &&
         !(cursor_ && cursor_->next_seq() < env_.session.retention().next_seq());
}

double connection::lag_ms() const {
  if (!cursor_) return 0;
  const auto* rec = env_.session.retention().find(cursor_->next_seq());
  if (rec == nullptr) return 0;
  return std::chrono::duration<double, std::milli>(clock_type::now() - rec->logged_at).count();
}

std::uint64_t connection::queue_bytes() const {
  return inflight_ + (cursor_ ? cursor_->lag_bytes(env_.session.retention()) : 0);
}

// ---- what the client is owed --------------------------------------------------------------

void connection::fill(std::vector<session::shared_bytes>& hold, std::uint64_t& n) {
  const auto& retention = env_.session.retention();
  const std::uint64_t limit = env_.cfg.delivery.client_queue_bytes;
  const std::uint64_t batch_max = std::min<std::uint64_t>(limit, 256u << 10);
  while (n < batch_max) {
    auto a = cursor_->next(retention, n, limit);
    if (auto* r = std::get_if<send_record>(&a)) {
      if (r->record == nullptr) break;
      if (oldest_in_write_ == clock_type::time_point{}) oldest_in_write_ = r->record->logged_at;
      if (auto b = record_for_client(*r->record)) {
        n += b->size();
        hold.push_back(std::move(b));
      }
      cursor_->done(*r);
      continue;
    }
    if (auto* s = std::get_if<send_skip>(&a)) {
      protocol::skip k;
      k.seq_begin = s->seq_begin;
      k.seq_end = s->seq_end;
      k.reason = static_cast<protocol::skip_reason>(s->cause);
      if (s->cause != skip_cause::late_join) {
        env_.log.debug("{}: SKIP records {}..{} ({})", who(), s->seq_begin, s->seq_end,
                       s->cause == skip_cause::expired ? "expired" : "live policy");
      }
      step_.on_skip();  // the records skipped leave the client's decoder behind
      auto b = encode_for_client(k);
      if (b) {
        n += b->size();
        hold.push_back(std::move(b));
      }
      cursor_->done(*s);
      continue;
    }
    if (auto* sp = std::get_if<read_spool>(&a)) {
      serve_from_spool(*sp, hold, n, batch_max);
      continue;
    }
    break;  // wait
  }
}

// A record client behind the retention log: its records from the spool, or (none there) a SKIP
// of what is gone.
void connection::serve_from_spool(const read_spool& sp, std::vector<session::shared_bytes>& hold, std::uint64_t& n,
                                  std::uint64_t batch_max) {
  auto* spool = env_.session.spool_file();
  if (spool != nullptr && spool->holds(sp.seq)) {
    auto buf = std::make_shared<std::vector<std::uint8_t>>();
    const auto next = spool->read(sp.seq, batch_max - std::min(batch_max, n), *buf);
    if (next > sp.seq) {
      spool_records_ += next - sp.seq;
      cursor_->served_from_spool(next, buf->size());
      append_spool_records(*buf, hold, n);
      return;
    }
  }
  auto s = cursor_->expire(env_.session.retention());
  env_.log.warn("{}: records {}..{} are no longer available (behind retention{}): SKIP", who(), s.seq_begin, s.seq_end,
                spool != nullptr ? " and the spool" : ", no spool");
  protocol::skip k{s.seq_begin, s.seq_end, protocol::skip_reason::expired};
  step_.on_skip();
  if (auto b = encode_for_client(k)) {
    n += b->size();
    hold.push_back(std::move(b));
  }
  cursor_->done(s);
}

// The fast path of a new record for a client that is waiting for one (subscribed, nothing being
// written or queued): its records straight onto the socket, without waking the writer. True when
// that wrote everything there was; false when the writer must take over (the socket's buffer is
// full, or the client is behind or has something else to send), with what was not written in
// carry_. Never blocks (the socket is non-blocking) and never closes: a failed write is left for
// the writer to meet and report.
bool connection::write_now() {
  if (!subscribed() || writing_ || !cursor_ || !control_.empty() || !carry_.empty()) return false;
  if (cursor_->lag_bytes(env_.session.retention()) > k_write_now_max_bytes) return false;
  now_hold_.clear();
  oldest_in_write_ = {};
  std::uint64_t n = 0;
  fill(now_hold_, n);
  if (now_hold_.empty()) return true;
  std::array<asio::const_buffer, 16> bufs;
  const std::size_t nb = std::min(now_hold_.size(), bufs.size());
  for (std::size_t i = 0; i < nb; ++i) bufs[i] = asio::buffer(*now_hold_[i]);
  boost::system::error_code ec;
  const std::size_t written = sock_.write_some(std::span(bufs.data(), nb), ec);
  const std::size_t w = ec ? 0 : written;
  bytes_out_ += w;
  env_.session.counters.bytes_out += w;
  if (w == n) {
    last_write_ = clock_type::now();
    if (oldest_in_write_ != clock_type::time_point{}) {
      env_.session.delivery.add_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(last_write_ - oldest_in_write_).count());
    }
    return true;
  }
  // The rest goes to the writer, from the first buffer not wholly written.
  std::size_t i = 0, left = w;
  while (left >= now_hold_[i]->size()) left -= now_hold_[i++]->size();
  carry_.assign(std::make_move_iterator(now_hold_.begin() + std::ptrdiff_t(i)), std::make_move_iterator(now_hold_.end()));
  carry_offset_ = left;
  inflight_ = n - w;
  return false;
}

asio::awaitable<void> connection::writer(std::shared_ptr<connection> self) {
  auto& c = *self;
  std::vector<session::shared_bytes> hold;
  std::vector<asio::const_buffer> bufs;
  while (c.link_ != link::closed) {
    hold.clear();
    bufs.clear();
    std::uint64_t n = 0;
    std::size_t skip = 0;
    if (!c.carry_.empty()) {  // write_now's unwritten rest first: it continues a record
      hold.swap(c.carry_);
      skip = c.carry_offset_;
      c.carry_offset_ = 0;
      for (const auto& h : hold) n += h->size();
      n -= skip;
    } else {
      c.oldest_in_write_ = {};
      while (!c.control_.empty()) {
        n += c.control_.front()->size();
        hold.push_back(std::move(c.control_.front()));
        c.control_.pop_front();
      }
      c.control_bytes_ = 0;
      if (c.subscribed() && c.cursor_) c.fill(hold, n);
    }
    if (hold.empty()) {
      if (c.link_ == link::closing) break;
      c.wake_.expires_at(clock_type::time_point::max());
      (void)co_await c.wake_.async_wait(use_tuple);
      continue;
    }
    for (const auto& h : hold) bufs.emplace_back(asio::buffer(*h) + (bufs.empty() ? skip : 0));
    c.writing_ = true;
    c.write_started_ = clock_type::now();
    c.inflight_ = n;
    auto [ec, written] = co_await asio::async_write(c.sock_, bufs, use_tuple);
    c.writing_ = false;
    c.inflight_ = 0;
    c.last_write_ = clock_type::now();
    if (!ec && c.oldest_in_write_ != clock_type::time_point{}) {
      c.env_.session.delivery.add_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(c.last_write_ - c.oldest_in_write_).count());
    }
    c.bytes_out_ += written;
    c.env_.session.counters.bytes_out += written;
    if (ec) {
      c.close_now("write failed: " + ec.message());
      co_return;
    }
  }
  c.close_now(c.link_ == link::closing ? "after ERROR or END" : "closed");
}

// ---- what the client says -----------------------------------------------------------------

client_facts connection::facts() const {
  client_facts f;
  f.monotonic_ns = net::mono_ns();
  f.utc_ns = net::utc_ns();
  const auto* p = env_.session.pipeline();
  f.session_started = p != nullptr && p->started();
  f.labels = p != nullptr ? &p->identity().labels : nullptr;
  f.next_seq = env_.session.retention().next_seq();
  f.session_ended = env_.session.ended();
  f.client_limit_reached = env_.client_limit_reached && env_.client_limit_reached();
  f.max_clients = env_.cfg.delivery.max_clients;
  return f;
}

void connection::carry_out(const std::vector<client_action>& actions) {
  for (const auto& action : actions) {
    if (!open()) return;
    std::visit(overloaded{
                   [&](const send_message& m) {
                     queue_control(m.message);
                     // After a WELCOME of version 2, both sides frame their records in it.
                     if (const auto* w = std::get_if<protocol::welcome>(&m.message); w && w->version >= 2) {
                       version_ = w->version;
                       decoder_.set_record_version(version_);
                     }
                   },
                   [&](const send_stats&) { queue_control(env_.stats(*this)); },
                   [&](const request_sync& r) {
                     if (r.rate_limited) {
                       env_.session.counters.sync_requests_ignored += 1;
                       return;
                     }
                     env_.session.counters.sync_requests += 1;
                     // Its next SYNC goes to it with its state (version 1 sends every SYNC so):
                     // the session makes no sync point for one client, so the log, the spool and
                     // everyone else's stream stay as they are (docs/protocol.md §4.10).
                     step_.reset();
                   },
                   [&](const start_delivery& d) {
                     const auto& log = env_.session.retention();
                     cursor_ = d.resume_after ? delivery_cursor::resume(d.cls, *d.resume_after, log)
                                              : delivery_cursor::join(d.cls, log);
                     step_.reset();  // its first SYNC goes with the state
                     wake_.cancel();
                   },
                   [&](const fail_client& f) {
                     if (f.code == protocol::error_code::too_many_clients) env_.session.counters.clients_rejected += 1;
                     fail(f.code, f.message, f.warn);
                   },
                   [&](const close_client& c) { close_now(c.why); },
                   [&](const log_info& l) { env_.log.info("{}: {}", who(), l.text); },
               },
               action);
  }
}

asio::awaitable<void> connection::reader(std::shared_ptr<connection> self) {
  auto& c = *self;
  std::array<std::uint8_t, 4096> buf{};
  std::vector<protocol::record> records;
  while (c.open()) {
    auto [ec, n] = co_await c.sock_.async_read_some(asio::buffer(buf), use_tuple);
    if (ec) {
      if (c.open()) {
        if (ec == asio::error::eof) c.close_now("the client disconnected");
        else c.close_now("read failed: " + ec.message());
      }
      co_return;
    }
    records.clear();
    auto r = c.decoder_.feed(std::span(buf.data(), n), records);
    for (auto& rec : records) {
      c.carry_out(c.protocol_.on_record(rec, c.facts()));
      if (!c.open()) co_return;
    }
    if (r.status == protocol::decode_status::error) {
      c.carry_out(c.protocol_.on_malformed(*r.failure));
      co_return;
    }
  }
}

}  // namespace knotstream::daemon
