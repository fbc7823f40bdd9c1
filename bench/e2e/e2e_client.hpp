#pragma once
/// \file
/// e2e_client: one benchmark client. A knotstream::client::connection on the caller's
/// io_context, every record through knotstream::session's sample_decoder, every decoded
/// sample checked against the reference recording, and for every KNOTS record the instants it
/// was received and decoded (CLOCK_MONOTONIC), for the latency figures (docs/performance.md).

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "knotstream/client/connection.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::bench {

/// Nanoseconds of CLOCK_MONOTONIC (std::chrono::steady_clock on Linux), the clock knotstreamd
/// stamps frame arrivals and TIME records with.
std::int64_t now_ns();

/// A thread that runs posted jobs in order. The clients' io threads only receive, stamp and hand
/// each record over, so that one client's decoding never delays another client's receive stamp.
class decode_worker {
 public:
  decode_worker();
  /// Runs every job already posted, then joins.
  ~decode_worker();
  decode_worker(const decode_worker&) = delete;
  decode_worker& operator=(const decode_worker&) = delete;
  void post(std::function<void()> job);
  /// Wait until every job posted so far has run.
  void drain();

 private:
  void run();
  std::mutex mutex_;
  std::condition_variable cv_, idle_cv_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  bool busy_ = false;
  std::thread thread_;
};

/// One KNOTS record as a client saw it.
struct batch_observation {
  std::uint64_t emitted_at = 0;  ///< session frame whose arrival made the daemon emit it
  std::uint64_t first = 0;       ///< first frame the decoder made final with it
  std::uint64_t count = 0;       ///< frames made final (0: none)
  std::int64_t received_ns = 0;  ///< the connection handed it over (io thread, before decoding)
  std::int64_t started_ns = 0;   ///< the decode worker took it up
  std::int64_t decoded_ns = 0;   ///< the sample decoder returned its frames (decode worker)
  bool final_flush = false;      ///< the batch the daemon flushed at END (emitted_at unknown)
};

/// A TIME record: the daemon's arrival stamp of one frame.
struct time_observation {
  std::uint64_t frame = 0;
  std::int64_t host_ns = 0;
};

/// What the decoded samples were checked against, and how.
struct reference {
  const trajectory* recording = nullptr;  ///< what the daemon replays (loaded the same way)
  std::uint64_t first_counter = 0;        ///< the replay's counter of recording frame 0
  double bound_mm = 0;
};

/// Sample check totals (codec::compare's definitions, frame by frame).
struct check_totals {
  std::uint64_t frames = 0;               ///< decoded frames checked
  std::uint64_t samples = 0;              ///< valid reference samples compared
  std::uint64_t violations = 0;           ///< valid samples off by more than the bound, or missing
  std::uint64_t validity_mismatches = 0;  ///< decoded valid where the reference is not, or v.v.
  std::uint64_t frames_out_of_order = 0;  ///< a decoded frame other than the previous + 1
  double max_error_mm = 0;
};

class e2e_client {
 public:
  /// Records are received on `io`'s thread and decoded and checked on `worker`.
  e2e_client(boost::asio::io_context& io, decode_worker& worker, client::client_options options,
             reference ref);
  ~e2e_client();
  e2e_client(const e2e_client&) = delete;
  e2e_client& operator=(const e2e_client&) = delete;

  void start();
  void stop();
  void request_stats();
  /// From now on, block the io thread in the next callback until release(): the client stops
  /// reading its socket. Only for a client alone on its io_context.
  void stall();
  void release();

  // Thread-safe progress for the main thread.
  [[nodiscard]] bool streaming() const { return batches_seen_.load() > 0; }
  [[nodiscard]] bool ended() const { return ended_.load(); }
  [[nodiscard]] std::uint64_t stats_replies() const { return stats_replies_.load(); }
  [[nodiscard]] std::uint64_t bytes_in() const { return conn_.counters().bytes_in; }
  [[nodiscard]] const std::string& name() const { return name_; }

  // Read after the io threads have stopped.
  [[nodiscard]] const std::vector<batch_observation>& batches() const { return batches_; }
  [[nodiscard]] const std::vector<time_observation>& times() const { return times_; }
  [[nodiscard]] const check_totals& check() const { return check_; }
  [[nodiscard]] std::uint64_t latency_frames() const { return latency_frames_; }
  [[nodiscard]] std::uint64_t batch_frames() const { return batch_frames_; }
  [[nodiscard]] std::uint64_t first_frame() const { return first_frame_; }
  [[nodiscard]] double rate_hz() const { return rate_hz_; }
  [[nodiscard]] std::uint64_t records() const { return records_; }
  [[nodiscard]] std::uint64_t decode_errors() const { return decode_errors_; }
  [[nodiscard]] std::uint64_t convention_mismatches() const { return convention_mismatches_; }
  [[nodiscard]] std::uint64_t skipped_records(protocol::skip_reason r) const;
  [[nodiscard]] std::uint64_t drop_frames() const { return drop_frames_; }
  [[nodiscard]] std::uint64_t gap_records() const { return gap_records_; }
  [[nodiscard]] const std::vector<std::pair<std::string, double>>& last_stats() const {
    return last_stats_;
  }
  [[nodiscard]] const session::sample_decoder_stats& decoder_stats() const {
    return decoder_.stats();
  }
  [[nodiscard]] std::uint64_t connects() const { return conn_.counters().connects; }

 private:
  void on_record(const protocol::record& r);
  void process(const protocol::record& r, std::int64_t received_ns);
  void check_frames();
  void wait_if_stalled();

  std::string name_;
  reference ref_;
  decode_worker& worker_;
  client::connection conn_;
  session::sample_decoder decoder_;
  std::vector<session::decoded_frame> out_;
  std::vector<batch_observation> batches_;
  std::vector<time_observation> times_;
  check_totals check_;
  std::uint64_t next_frame_ = 0;
  bool have_next_ = false;
  std::uint64_t latency_frames_ = 0, batch_frames_ = 0, first_frame_ = 0;
  double rate_hz_ = 0;
  std::uint64_t records_ = 0, decode_errors_ = 0, convention_mismatches_ = 0;
  std::uint64_t skipped_[4] = {0, 0, 0, 0};
  std::uint64_t drop_frames_ = 0, gap_records_ = 0;
  std::mutex stats_mutex_;
  std::vector<std::pair<std::string, double>> last_stats_;
  std::atomic<std::uint64_t> batches_seen_{0};
  std::atomic<std::uint64_t> stats_replies_{0};
  std::atomic<bool> ended_{false};
  std::atomic<bool> stall_{false};
  std::mutex stall_mutex_;
  std::condition_variable stall_cv_;
  bool released_ = false;
};

}  // namespace knotstream::bench
