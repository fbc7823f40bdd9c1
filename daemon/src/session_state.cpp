#include "session_state.hpp"

#include "knotstream/daemon/auth.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "net.hpp"

namespace knotstream::daemon {

session_state::session_state(const config& c, std::shared_ptr<spdlog::logger> log)
    : cfg_(c), log_(std::move(log)), retention_(c.delivery.retention, c.delivery.retention_max_bytes) {
  random_bytes(id_);
  if (!cfg_.spool.directory.empty()) {
    spool_ = std::make_unique<spool>(cfg_.spool.directory, cfg_.spool.rotate_bytes, cfg_.spool.rotate_interval,
                                     "session-" + net::hex(std::span(id_).first(8)));
  }
}

// Log the records made (`arrival_ns`: the host time of the frame that made them, for the
// processing histogram; 0: none) and hand them to every client waiting for records.
void session_state::publish(std::int64_t arrival_ns) {
  // Most frames produce no record (a batch closes every max_latency): waking every writer then
  // would cost a coroutine resumption per client per frame for nothing (32 000/s at 1 kHz × 32).
  if (scratch_.empty()) return;
  const auto now = clock_type::now();
  for (auto& r : scratch_) {
    if (spool_) spool_->append(r, now);
    retention_.append(std::move(r), now);
  }
  scratch_.clear();
  if (arrival_ns > 0) processing.add_ns(net::mono_ns() - arrival_ns);
  if (on_records) on_records();
}

void session_state::source_connected(const session::source_identity& id, const std::string& what) {
  source_state_ = "source connected: " + what;
  log_->info("{}", source_state_);
  if (stopping_ || ended_) return;
  if (!pipeline_) {
    session::pipeline_config pc = pipeline_config_for(cfg_.codec);
    pc.session = id_;
    auto p = session::session_pipeline::create(pc, id);
    if (!p) {
      log_->error("cannot start a session for this source: {}", p.err().message);
      return;
    }
    pipeline_.emplace(std::move(*p));
    log_->info("session {} started: error bound {} mm, max latency {} ms", net::hex(id_), cfg_.codec.error_bound_mm,
               cfg_.codec.max_latency.count());
    return;
  }
  if (id.labels != pipeline_->identity().labels) {
    log_->warn("the source reconnected with other markers ({} instead of {}); frames that do not match the "
               "session are ignored", id.labels.size(), pipeline_->identity().labels.size());
  }
  pipeline_->device_event(protocol::device_event_kind::connected, "connected: " + id.device_model + " " + id.device_serial, scratch_);
  publish();
}

void session_state::source_frame(const frame& f) {
  if (!pipeline_ || pipeline_->finished()) return;
  const auto before = pipeline_->counters().frames_dropped;
  pipeline_->push(f, net::utc_ns(), scratch_);
  if (pipeline_->counters().frames_dropped != before) {
    log_->warn("device frames lost: {} so far", pipeline_->counters().frames_dropped);
  }
  publish(f.host_time_ns);
}

void session_state::source_dropped(std::uint64_t b, std::uint64_t e, protocol::drop_reason reason) {
  if (reason == protocol::drop_reason::host_overflow) {
    counters.host_overflow_frames += e - b;
    log_->warn("host overflow: frames {}..{} dropped before encoding (the daemon's loop is too slow)", b, e);
  } else {
    log_->warn("device reports frames {}..{} lost", b, e);
  }
  if (!pipeline_ || pipeline_->finished()) return;
  pipeline_->dropped(b, e, reason, scratch_);
  publish();
}

void session_state::source_disconnected(const std::string& why) {
  source_state_ = "source disconnected: " + why;
  log_->warn("{}", source_state_);
  if (!pipeline_ || pipeline_->finished()) return;
  pipeline_->device_event(protocol::device_event_kind::disconnected, why, scratch_);
  publish();
}

void session_state::source_error(const std::string& what) {
  log_->error("source: {}", what);
  if (!pipeline_ || pipeline_->finished()) return;
  pipeline_->device_event(protocol::device_event_kind::error, what, scratch_);
  publish();
}

void session_state::source_finished(const std::string& why) {
  source_state_ = "source ended: " + why;
  log_->info("the source ended: {}", why);
  end_session(protocol::end_reason::source_ended);
  if (on_finished) on_finished();
}

void session_state::end_session(protocol::end_reason reason) {
  if (ended_) return;
  ended_ = true;
  if (pipeline_ && !pipeline_->finished()) {
    pipeline_->finish(reason, scratch_);
    publish();
    const auto& c = pipeline_->counters();
    // The ratio over what the spool stores (version 1 records; docs/protocol.md §9.9).
    log_->info("session ended: {} frames, {} dropped, {} knots in {} KNOTS records, {} payload bytes, "
               "{} record bytes (version 1, as spooled): ratio {}",
               c.frames_in, c.frames_dropped, c.knots, c.knot_records, c.payload_bytes, c.record_bytes,
               session::describe({c.raw_bytes, c.record_bytes, c.payload_bytes, 0}));
  }
  if (spool_) spool_->flush();
}

void session_state::close_spool() {
  if (spool_) spool_->close();
}

void session_state::sweep(clock_type::time_point now) {
  retention_.trim(now);
  if (!spool_) return;
  if (now - last_flush_ >= cfg_.spool.flush_interval) {
    spool_->flush();
    last_flush_ = now;
  }
  const auto& st = spool_->status();
  if (!st.healthy && !spool_reported_unhealthy_) {
    log_->error("spool: write failed ({}); {} records not on disk; capture continues, the spool retries at the next SYNC",
                st.last_error, st.records_lost);
    spool_reported_unhealthy_ = true;
  } else if (st.healthy && spool_reported_unhealthy_) {
    log_->warn("spool: writing again to {}", st.current_file.string());
    spool_reported_unhealthy_ = false;
  }
}

}  // namespace knotstream::daemon
