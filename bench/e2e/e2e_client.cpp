#include "e2e_client.hpp"

#include <chrono>

#include "knotstream/codec/descriptor.hpp"

namespace knotstream::bench {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

decode_worker::decode_worker() : thread_([this] { run(); }) {}

decode_worker::~decode_worker() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void decode_worker::post(std::function<void()> job) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
}

void decode_worker::drain() {
  std::unique_lock lock(mutex_);
  idle_cv_.wait(lock, [&] { return jobs_.empty() && !busy_; });
}

void decode_worker::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stop_ and nothing left
    auto job = std::move(jobs_.front());
    jobs_.pop_front();
    busy_ = true;
    lock.unlock();
    job();
    lock.lock();
    busy_ = false;
    if (jobs_.empty()) idle_cv_.notify_all();
  }
}

e2e_client::e2e_client(boost::asio::io_context& io, decode_worker& worker,
                       client::client_options options, reference ref)
    : name_(options.client_name),
      ref_(ref),
      worker_(worker),
      conn_(io.get_executor(), std::move(options),
            client::client_handler{[this](const protocol::record& r) { on_record(r); }, {}, {}}) {}

e2e_client::~e2e_client() { release(); }

void e2e_client::start() { conn_.start(); }
void e2e_client::stop() { conn_.stop(); }
void e2e_client::request_stats() { conn_.request_stats(); }

void e2e_client::stall() { stall_.store(true); }

void e2e_client::release() {
  {
    std::lock_guard lock(stall_mutex_);
    released_ = true;
  }
  stall_.store(false);
  stall_cv_.notify_all();
}

void e2e_client::wait_if_stalled() {
  if (!stall_.load()) return;
  std::unique_lock lock(stall_mutex_);
  stall_cv_.wait(lock, [&] { return released_; });
}

std::uint64_t e2e_client::skipped_records(protocol::skip_reason r) const {
  const auto i = static_cast<std::size_t>(r);
  return i < 4 ? skipped_[i] : 0;
}

void e2e_client::on_record(const protocol::record& r) {
  wait_if_stalled();
  const std::int64_t received = now_ns();
  if (const auto* st = std::get_if<protocol::stats>(&r.body)) {
    std::lock_guard lock(stats_mutex_);
    last_stats_.clear();
    for (const auto& e : st->entries) last_stats_.emplace_back(e.name, e.value);
    stats_replies_.fetch_add(1);
    return;
  }
  worker_.post([this, r, received] { process(r, received); });
}

void e2e_client::process(const protocol::record& r, std::int64_t received) {
  const std::int64_t started = now_ns();
  ++records_;
  if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) {
    if (auto cd = codec::parse_descriptor(d->codec_descriptor)) {
      latency_frames_ = cd->max_latency_frames;
      batch_frames_ = cd->batch_frames;
    }
    first_frame_ = d->first_frame;
    // The replay numbers its frames from its own first counter: row (frame - first) % frames.
    ref_.first_counter = d->first_frame;
    rate_hz_ = d->rate_hz;
  } else if (const auto* t = std::get_if<protocol::time_sync>(&r.body)) {
    times_.push_back({t->device_frame, t->host_monotonic_ns});
  } else if (const auto* s = std::get_if<protocol::skip>(&r.body)) {
    const auto i = static_cast<std::size_t>(s->reason);
    if (i < 4) skipped_[i] += s->seq_end - s->seq_begin;
  } else if (const auto* dr = std::get_if<protocol::drop>(&r.body)) {
    drop_frames_ += dr->frame_end - dr->frame_begin;
  } else if (std::holds_alternative<protocol::gap>(r.body)) {
    ++gap_records_;
  }

  out_.clear();
  if (!decoder_.on_record(r, out_).ok()) ++decode_errors_;
  const std::int64_t decoded = now_ns();

  if (const auto* k = std::get_if<protocol::knots>(&r.body)) {
    batch_observation b;
    // The daemon's session pipeline: a batch emitted at frame L completes the frames below
    // L + 1 - max_latency_frames (frame_end), so L = frame_end - 1 + max_latency_frames.
    b.emitted_at = k->frame_end - 1 + latency_frames_;
    b.received_ns = received;
    b.started_ns = started;
    b.decoded_ns = decoded;
    b.count = out_.size();
    if (!out_.empty()) {
      b.first = out_.front().frame;
      // The sample decoder makes frames final through decoded_through - latency: the last one
      // must be frame_end - 1, or the emission frame derived above is wrong.
      if (out_.back().frame + 1 != k->frame_end) {
        ++convention_mismatches_;
        b.final_flush = true;  // allowed only for the last batch before END (see below)
      }
    }
    batches_.push_back(b);
    batches_seen_.fetch_add(1);
  }
  check_frames();
  if (std::holds_alternative<protocol::end>(r.body)) {
    // At END the daemon flushes the encoder: that last batch completes every frame it was given,
    // so its frame_end does not follow the latency rule and its emission frame is unknown.
    if (!batches_.empty() && batches_.back().final_flush) --convention_mismatches_;
    out_.clear();
    decoder_.finish(out_);
    check_frames();
    ended_.store(true);
  }
}

void e2e_client::check_frames() {
  const trajectory& t = *ref_.recording;
  const std::size_t n = t.marker_count();
  for (const auto& f : out_) {
    if (have_next_ && f.frame != next_frame_) ++check_.frames_out_of_order;
    next_frame_ = f.frame + 1;
    have_next_ = true;
    ++check_.frames;
    if (f.frame < ref_.first_counter || f.positions_mm.size() != n) {
      check_.validity_mismatches += n;
      continue;
    }
    const std::size_t row = std::size_t((f.frame - ref_.first_counter) % t.frames);
    for (std::size_t m = 0; m < n; ++m) {
      const std::size_t i = t.index(row, m);
      const bool rv = t.valid[i] != 0 && t.positions_mm[i].finite();
      const bool dv = f.valid[m] != 0;
      if (rv != dv) ++check_.validity_mismatches;
      if (!rv) continue;
      ++check_.samples;
      if (!dv) {
        ++check_.violations;
        continue;
      }
      const double e = distance(t.positions_mm[i], f.positions_mm[m]);
      if (!(e <= ref_.bound_mm)) ++check_.violations;
      if (e > check_.max_error_mm) check_.max_error_mm = e;
    }
  }
}

}  // namespace knotstream::bench
