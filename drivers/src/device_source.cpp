#include "knotstream/drivers/device_source.hpp"

#include <stdexcept>

#include "knotstream/packets/link_budget.hpp"

namespace knotstream::drivers {

namespace kp = knotstream::packets;

namespace {

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

const char* event_name(source_event_kind k) {
  switch (k) {
    case source_event_kind::connected: return "connected";
    case source_event_kind::disconnected: return "disconnected";
    case source_event_kind::dropped: return "dropped";
    case source_event_kind::error: return "error";
  }
  return "unknown";
}

/// Routes what the decoder finds: frames and gaps to the sink, replies to the handshake.
class device_source::handler final : public kp::stream_handler {
 public:
  explicit handler(device_source& s) : s_(s) {}
  void on_frame(frame& f) override {
    ++s_.frames_;
    s_.sink_->on_frame(std::move(f));
  }
  void on_dropped(const kp::dropped_range& r) override {
    source_event e;
    e.kind = source_event_kind::dropped;
    e.first = r.first;
    e.count = r.count;
    e.message = std::to_string(r.count) + " frame(s) lost from counter " + std::to_string(r.first);
    s_.sink_->on_event(e);
  }
  void on_reply(const kp::packet& p) override {
    s_.replies_.push_back({p.id, p.seq, std::vector<std::uint8_t>(p.payload.begin(), p.payload.end())});
  }

 private:
  device_source& s_;
};

device_source::device_source(std::unique_ptr<byte_link> link, device_options options)
    : link_(std::move(link)), options_(options) {
  if (options_.rate_hz != 0 && (options_.rate_hz < kp::k_min_rate_hz || options_.rate_hz > kp::k_max_rate_hz))
    throw std::invalid_argument("device rate " + std::to_string(options_.rate_hz) + " Hz is outside 60-1000 Hz");
  description_ = link_->describe();
  buf_.resize(65536);
}

device_source::~device_source() { stop(); }

void device_source::start(frame_sink& sink) {
  if (thread_.joinable()) throw std::logic_error("device_source already started");
  sink_ = &sink;
  stop_.store(false);
  {
    std::lock_guard lock(wait_mutex_);
    arrived_ = false;
  }
  hotplug_.store(link_->watch_arrivals([this] { on_arrival(); }));
  thread_ = std::thread([this] { run(); });
}

// Called on the link's thread (libusb's event thread, inside its hotplug callback): only flag
// the arrival and wake the reconnect logic, which opens the device on the source's thread.
void device_source::on_arrival() {
  {
    std::lock_guard lock(wait_mutex_);
    arrived_ = true;
  }
  wait_cv_.notify_all();
}

void device_source::stop() {
  {
    std::lock_guard lock(wait_mutex_);
    stop_.store(true);
  }
  wait_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  link_->watch_arrivals({});  // after this no notice reaches this object
}

source_stats device_source::stats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_;
}

std::string device_source::describe() const { return description_; }

std::optional<source_identity> device_source::identity() const {
  std::lock_guard lock(stats_mutex_);
  if (!identity_) return std::nullopt;
  // The device delivers marker positions only: no kinds, every channel in mm.
  source_identity id;
  id.labels = identity_->labels;
  id.rate_hz = double(identity_->rate_hz);
  id.model = identity_->model;
  id.firmware = identity_->firmware;
  id.serial = identity_->serial;
  return id;
}

void device_source::publish_stats() {
  std::lock_guard lock(stats_mutex_);
  stats_.stream = decoder_.stats();
  stats_.frames = frames_;
}

void device_source::emit(source_event_kind kind, std::string message) {
  {
    std::lock_guard lock(stats_mutex_);
    if (kind == source_event_kind::connected) ++stats_.connects;
    if (kind == source_event_kind::disconnected) ++stats_.disconnects;
    if (kind == source_event_kind::error) ++stats_.errors;
  }
  source_event e;
  e.kind = kind;
  e.message = std::move(message);
  sink_->on_event(e);
}

device_source::wake device_source::wait_backoff(std::chrono::milliseconds d) {
  std::unique_lock lock(wait_mutex_);
  wait_cv_.wait_for(lock, d, [this] { return stop_.load() || arrived_; });
  if (stop_.load()) return wake::stop;
  return arrived_ ? wake::arrival : wake::timeout;
}

bool device_source::pump(std::chrono::milliseconds timeout, std::string& why) {
  auto n = link_->read(buf_, timeout);
  if (!n) {
    why = n.err().message;
    return false;
  }
  if (*n > 0) {
    handler h(*this);
    decoder_.feed(std::span(buf_).first(*n), h, steady_now_ns());
    publish_stats();
  }
  return true;
}

result<device_source::reply> device_source::transact(kp::msg_id command, std::uint16_t arg, const char* what) {
  const std::uint8_t seq = ++seq_;
  std::vector<std::uint8_t> bytes;
  if (command == kp::msg_id::set_rate) {
    kp::append_set_rate(bytes, seq, arg);
  } else {
    kp::append_command(bytes, command, seq);
  }
  if (auto w = link_->write(bytes); !w) return w.err();
  const auto deadline = std::chrono::steady_clock::now() + options_.reply_timeout;
  while (!stop_.load()) {
    for (auto it = replies_.begin(); it != replies_.end(); ++it) {
      if (it->seq != seq) continue;
      reply r = std::move(*it);
      replies_.erase(it);
      return r;
    }
    replies_.clear();  // replies to older commands: stale
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline)
      return make_error(std::string("no reply to ") + what + " within " +
                        std::to_string(options_.reply_timeout.count()) + " ms from " + description_ +
                        ": is a DVMC-8820-style device (or knotstream-sim) on the other end?");
    std::string why;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
    if (!pump(std::min(left + std::chrono::milliseconds(1), options_.read_timeout), why)) return make_error(why);
  }
  return make_error("stopped");
}

device_source::session_end device_source::session() {
  // A reply is an ack, or an error reply that refuses the command.
  auto expect_ack = [&](kp::msg_id command, std::uint16_t arg, const char* what, bool& fatal) -> result<void> {
    auto r = transact(command, arg, what);
    if (!r) return r.err();
    if (r->id == kp::msg_id::ack) return {};
    if (r->id == kp::msg_id::error) {
      auto e = kp::parse_error(r->payload);
      if (e && (e->code == kp::error_code::link_capacity || e->code == kp::error_code::out_of_range)) fatal = true;
      return make_error(std::string("device refused ") + what + ": " +
                        (e ? std::string(kp::describe(e->code)) + (e->text.empty() ? "" : ": " + e->text)
                           : std::string("malformed error reply")));
    }
    return make_error(std::string("unexpected reply to ") + what);
  };

  auto id_reply = transact(kp::msg_id::identify, 0, "identify");
  if (!id_reply) {
    emit(source_event_kind::error, id_reply.err().message);
    return session_end::reconnect;
  }
  auto id = kp::parse_identify_reply(id_reply->payload);
  if (!id) {
    emit(source_event_kind::error, "bad identify reply from " + description_ + ": " + id.err().describe());
    return session_end::reconnect;
  }
  const std::uint16_t rate = options_.rate_hz != 0 ? options_.rate_hz : id->rate_hz;
  if (auto fits = kp::check_link(link_->baud(), id->labels.size(), id->frame_encoding, rate); !fits) {
    emit(source_event_kind::error, "refusing " + description_ + ": " + fits.err().message);
    return session_end::fatal;
  }
  bool fatal = false;
  if (options_.rate_hz != 0 && options_.rate_hz != id->rate_hz) {
    if (auto ok = expect_ack(kp::msg_id::set_rate, rate, "set-rate", fatal); !ok) {
      emit(source_event_kind::error, ok.err().message);
      return fatal ? session_end::fatal : session_end::reconnect;
    }
    id->rate_hz = rate;
  }
  if (auto ok = expect_ack(kp::msg_id::start, 0, "start", fatal); !ok) {
    emit(source_event_kind::error, ok.err().message);
    return fatal ? session_end::fatal : session_end::reconnect;
  }
  {
    std::lock_guard lock(stats_mutex_);
    identity_ = *id;
  }
  emit(source_event_kind::connected, id->model + " serial " + id->serial + " firmware " + id->firmware + ", " +
                                         std::to_string(id->labels.size()) + " markers at " + std::to_string(rate) +
                                         " Hz (" + kp::encoding_name(id->frame_encoding) + ") on " + description_);
  // A device that restarted behind a link that stayed (power cycle behind a USB-serial adapter)
  // goes silent: after stall_timeout without a byte the session starts again.
  auto last_bytes = std::chrono::steady_clock::now();
  std::uint64_t seen = decoder_.stats().packets.bytes_in;
  while (!stop_.load()) {
    std::string why;
    if (!pump(options_.read_timeout, why)) {
      emit(source_event_kind::disconnected, description_ + ": " + why);
      return session_end::reconnect;
    }
    replies_.clear();
    const auto now = std::chrono::steady_clock::now();
    if (const std::uint64_t in = decoder_.stats().packets.bytes_in; in != seen) {
      seen = in;
      last_bytes = now;
    } else if (now - last_bytes >= options_.stall_timeout) {
      emit(source_event_kind::disconnected,
           description_ + ": no data for " + std::to_string(options_.stall_timeout.count()) +
               " ms; restarting the stream");
      return session_end::reconnect;
    }
  }
  return session_end::stop;
}

void device_source::run() {
  // With arrival notices the device announces its return, so the polling in between (a safety
  // net for a missed notice, or a permission fixed without a re-plug) can be slow.
  const auto backoff_max = hotplug_.load() ? std::max(options_.hotplug_backoff_max, options_.backoff_max)
                                           : options_.backoff_max;
  auto backoff = options_.backoff_min;
  // Waits between reopens; an arrival ends the wait and restarts the backoff from its minimum
  // (the device may need a moment before it can be opened: udev applying its permissions).
  auto wait = [&]() {
    const wake w = wait_backoff(backoff);
    if (w == wake::arrival) {
      std::lock_guard lock(stats_mutex_);
      ++stats_.arrivals;
    }
    backoff = w == wake::arrival ? options_.backoff_min : std::min(backoff * 2, backoff_max);
    return w != wake::stop;
  };
  std::string last_error;
  while (!stop_.load()) {
    {
      // Taken before open(): an arrival from now on is after this attempt, and wakes the next wait.
      std::lock_guard lock(wait_mutex_);
      arrived_ = false;
    }
    auto opened = link_->open();
    if (!opened) {
      // One error event per distinct problem, not one per retry.
      if (opened.err().message != last_error) emit(source_event_kind::error, opened.err().message);
      last_error = opened.err().message;
      if (!wait()) break;
      continue;
    }
    last_error.clear();
    decoder_.reconnected();  // a partial packet of the old connection must not join the new one
    replies_.clear();
    const std::uint64_t frames_before = frames_;
    const session_end end = session();
    link_->close();
    publish_stats();
    if (end == session_end::stop) break;
    if (end == session_end::fatal) {
      failed_.store(true);
      break;
    }
    // It streamed: retry quickly. A device that answers but sends nothing (it refuses start, or
    // stays silent) is retried with the backoff growing, as a device that cannot be opened.
    if (frames_ > frames_before) backoff = options_.backoff_min;
    if (!wait()) break;
  }
  link_->close();
  publish_stats();
}

}  // namespace knotstream::drivers
