#pragma once
/// \file
/// server: knotstreamd's imperative shell. One io_context; the listener, every client
/// connection, the session pipeline, the retention log, the spool and the optional Prometheus
/// endpoint all live on it. The frame source runs on its own thread and reaches the server only
/// through sink() (a drivers::frame_sink), which posts to the io_context and never blocks a
/// device (only an unpaced replay is held back until the loop has caught up).
///
/// Decisions are delegated to the pure core: session_pipeline (what records the session has),
/// client_protocol (what a client's record means), delivery_cursor (what each client gets next),
/// retention_log (what is kept). The counters are counters.hpp's table. The parts of the shell
/// are private (daemon/src: source_bridge, session_state, connection, connection_manager,
/// metrics_http).

#include <boost/asio/io_context.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "knotstream/daemon/config.hpp"
#include "knotstream/drivers/frame_source.hpp"

namespace spdlog {
class logger;
}

namespace knotstream::daemon {

/// A snapshot of the daemon's counters (io_context thread only).
struct server_totals {
  std::uint64_t frames_in = 0;
  std::uint64_t frames_dropped = 0;
  std::uint64_t host_overflow_frames = 0;
  std::uint64_t crc_errors = 0;             ///< device packets with a bad CRC-32 (the driver's count)
  std::uint64_t device_frames_dropped = 0;  ///< frames the device's counter says were lost (driver)
  std::uint64_t bytes_skipped = 0;          ///< device bytes outside any packet (driver)
  std::uint64_t source_connects = 0;
  std::uint64_t source_disconnects = 0;
  double max_error_mm = 0;                  ///< largest reconstruction error of a committed sample
  std::uint64_t records = 0;
  std::uint64_t knots = 0;
  std::uint64_t bytes_out = 0;
  std::uint64_t clients = 0;
  std::uint64_t clients_rejected = 0;
  std::uint64_t clients_dropped_slow = 0;
  bool session_ended = false;
  bool spool_healthy = true;
};

class server {
 public:
  /// `token`: the pre-shared token (empty: none, loopback clients only). Throws
  /// std::runtime_error for a spool directory that cannot be used.
  server(boost::asio::io_context& io, const config& c, std::vector<std::uint8_t> token,
         std::shared_ptr<spdlog::logger> log);
  server(const server&) = delete;
  server& operator=(const server&) = delete;
  ~server();

  /// Bind the listener (and the metrics endpoint) and start accepting. Throws
  /// std::runtime_error naming the address when it cannot bind.
  void start();
  /// The bound ports (after start; useful with port 0).
  [[nodiscard]] std::uint16_t port() const;
  [[nodiscard]] std::uint16_t metrics_port() const;

  /// The sink the frame source calls, from its own thread. Valid for the server's lifetime.
  drivers::frame_sink& sink();
  /// Name the source whose frames reach sink(), before source.start(sink()): its identity
  /// (markers, rate, device) is read when it connects, and its counters (CRC errors, frames the
  /// device dropped, bytes skipped, connects) go into STATS, the metrics and totals(). The source
  /// must outlive the server. A replay source (config source.kind) ends the session when it
  /// reports its end.
  void attach(const drivers::frame_source& source);

  /// Finish: END to every client (flushing what they are owed, for at most `drain`), close the
  /// spool, stop listening; then call `done` on the io_context. Idempotent.
  void shutdown(std::function<void()> done, std::chrono::milliseconds drain = std::chrono::milliseconds(3000));

  /// Called (on the io_context) when the source ends for good.
  void on_source_finished(std::function<void()> f);
  /// A status line for systemd's STATUS= ("3 clients, 1200 frames/s, ratio 14.2, spool ok").
  [[nodiscard]] std::string status_line() const;
  /// Counters (io_context thread only).
  [[nodiscard]] server_totals totals() const;
  /// Prometheus text exposition of every counter (io_context thread only).
  [[nodiscard]] std::string metrics_text() const;

 private:
  struct impl;
  std::shared_ptr<impl> impl_;
};

}  // namespace knotstream::daemon
