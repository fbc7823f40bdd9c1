#pragma once
// session_state: the session as the server holds it — the pipeline that turns the source's frames
// into numbered records, the retention log and the spool they go to, the session's counters and
// latency histograms. It hears the source (source_listener) and tells the clients when records
// arrived (on_records). io_context thread only.
#include <spdlog/logger.h>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "knotstream/daemon/config.hpp"
#include "knotstream/daemon/counters.hpp"
#include "knotstream/daemon/latency_histogram.hpp"
#include "knotstream/daemon/retention_log.hpp"
#include "knotstream/daemon/spool.hpp"
#include "knotstream/session/session_pipeline.hpp"
#include "source_bridge.hpp"

namespace knotstream::daemon {

class session_state final : public source_listener {
 public:
  using clock_type = std::chrono::steady_clock;

  /// A new session with a random id; opens the spool when one is configured (throws
  /// std::runtime_error when its directory cannot be used).
  session_state(const config& c, std::shared_ptr<spdlog::logger> log);

  // source_listener: the source's frames and events, posted by the source_bridge.
  void source_connected(const session::source_identity& id, const std::string& what) override;
  void source_frame(const frame& f) override;
  void source_dropped(std::uint64_t b, std::uint64_t e, protocol::drop_reason reason) override;
  void source_disconnected(const std::string& why) override;
  void source_error(const std::string& what) override;
  void source_finished(const std::string& why) override;

  /// END the session (once): its last records to the log and the spool.
  void end_session(protocol::end_reason reason);
  /// Periodic housekeeping: trim the retention log, flush the spool, log its health changes.
  void sweep(clock_type::time_point now);
  /// Stop (shutdown): frames that still arrive are ignored; close the spool.
  void stop() noexcept { stopping_ = true; }
  void close_spool();

  [[nodiscard]] const protocol::session_id& id() const noexcept { return id_; }
  [[nodiscard]] const retention_log& retention() const noexcept { return retention_; }
  /// The spool, or nullptr when there is none.
  [[nodiscard]] spool* spool_file() noexcept { return spool_.get(); }
  [[nodiscard]] const spool* spool_file() const noexcept { return spool_.get(); }
  /// The pipeline, or nullptr before the source first said what it is.
  [[nodiscard]] const session::session_pipeline* pipeline() const noexcept { return pipeline_ ? &*pipeline_ : nullptr; }
  [[nodiscard]] bool ended() const noexcept { return ended_; }
  [[nodiscard]] const std::string& source_state() const noexcept { return source_state_; }

  /// The session's share of the counters (the registry adds the clients).
  daemon_counters counters;
  /// The daemon's own share of a frame's latency: from the frame's arrival (the source's host
  /// stamp) to its records in the log, for frames that made records; and from a record's logging
  /// to the end of its write to a client's socket (retention, not spool).
  latency_histogram processing;
  latency_histogram delivery;
  /// Called when records were appended (the registry wakes the clients).
  std::function<void()> on_records;
  /// Called when the source ends for good.
  std::function<void()> on_finished;

 private:
  void publish(std::int64_t arrival_ns = 0);

  const config& cfg_;
  std::shared_ptr<spdlog::logger> log_;
  protocol::session_id id_{};
  retention_log retention_;
  std::optional<session::session_pipeline> pipeline_;
  std::unique_ptr<spool> spool_;
  bool spool_reported_unhealthy_ = false;
  clock_type::time_point last_flush_ = clock_type::now();
  std::vector<logged_record> scratch_;
  bool stopping_ = false;
  bool ended_ = false;
  std::string source_state_ = "waiting for the source";
};

}  // namespace knotstream::daemon
