#pragma once
/// \file
/// The daemon's counters, listed once: counter_table() names each one for STATS
/// (docs/protocol.md §4.11) and for Prometheus (docs/operations.md "Metrics"), with its type, its
/// help and where it is read from; STATS, the Prometheus text and server::totals() are all
/// rendered from it, so adding a counter is one row and no output can miss it. Not thread-safe
/// (the server calls it on its io_context).

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "knotstream/daemon/latency_histogram.hpp"
#include "knotstream/daemon/server.hpp"
#include "knotstream/daemon/spool.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::daemon {

/// The server's own counts (the rest come from the pipeline, the source and the spool).
struct daemon_counters {
  std::uint64_t host_overflow_frames = 0;  ///< frames dropped before encoding: the loop was behind
  std::uint64_t clients_rejected = 0;      ///< refused: the client limit at HELLO, no token and not loopback at connect
  std::uint64_t clients_dropped_slow = 0;  ///< disconnected by the stall timeout
  std::uint64_t handshakes_evicted = 0;    ///< closed in their handshake to make room for a new connection
  std::uint64_t sync_requests = 0;         ///< SYNC_REQUESTs honoured (the client's next SYNC with its state)
  std::uint64_t sync_requests_ignored = 0; ///< SYNC_REQUESTs over a client's rate (one per 100 ms)
  std::uint64_t bytes_out = 0;             ///< written to client sockets
};

/// Everything the counters are read from, at one moment.
struct counter_sources {
  const session::session_counters& session;
  const drivers::source_stats& source;
  const daemon_counters& daemon;
  const spool_status* spool = nullptr;  ///< nullptr: no spool
  double error_bound_mm = 0;
  std::uint64_t clients = 0;
  std::uint64_t session_records = 0;    ///< records the session has numbered (the next seq)
  std::uint64_t retention_bytes = 0;
  bool session_ended = false;
  std::uint64_t handshaking = 0;        ///< connections in their handshake now (no HELLO accepted yet)
};

/// Prometheus metric types.
enum class metric_type : std::uint8_t { counter = 0, gauge = 1 };

/// Where server::totals() puts a counter (none: not in totals()).
using total_field = std::variant<std::monostate, std::uint64_t server_totals::*, double server_totals::*,
                                 bool server_totals::*>;

/// One counter.
struct counter_row {
  std::string_view stats_name;       ///< STATS entry name; empty: not in STATS
  std::string_view prometheus_name;  ///< metric name; empty: not in the Prometheus text
  metric_type type = metric_type::counter;
  std::string_view help;             ///< the metric's HELP line
  double (*get)(const counter_sources&) = nullptr;
  bool needs_spool = false;          ///< only exported to Prometheus when there is a spool
  total_field total;
};

/// Every session-wide counter, in STATS order.
[[nodiscard]] std::span<const counter_row> counter_table();

/// The latency histograms (STATS `<name>_us_p50/_p99/_max`, Prometheus summaries).
struct latency_sources {
  const latency_histogram& processing;  ///< frame arrival to its records in the log
  const latency_histogram& delivery;    ///< record logged to written to a client socket
};

/// One client's counters (STATS client.*, Prometheus knotstream_client_*{client="id"}).
struct client_values {
  std::uint64_t id = 0;
  std::uint64_t queue_bytes = 0;
  double lag_ms = 0;
  std::uint64_t skipped = 0;
  std::uint64_t bytes_out = 0;
  double latency_ms = 0;
  std::uint64_t next_seq = 0;
};

/// The STATS record: every row with a STATS name, the histograms and, for a client's request,
/// that client's counters. NaN values are sent as 0.
[[nodiscard]] protocol::stats render_stats(const counter_sources& s, const latency_sources& l, const client_values* client);
/// The Prometheus text exposition (format 0.0.4) of every row with a Prometheus name, the
/// histograms, and each client's gauges.
[[nodiscard]] std::string render_prometheus(const counter_sources& s, const latency_sources& l,
                                            std::span<const client_values> clients);
/// server::totals(): every row with a totals field.
[[nodiscard]] server_totals render_totals(const counter_sources& s);

}  // namespace knotstream::daemon
