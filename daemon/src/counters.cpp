#include "knotstream/daemon/counters.hpp"

#include <array>
#include <charconv>
#include <cmath>

namespace knotstream::daemon {
namespace {

using mt = metric_type;
using st = server_totals;
using cs = counter_sources;

double u(std::uint64_t v) { return static_cast<double>(v); }

const std::vector<counter_row>& rows() {
  static const std::vector<counter_row> table = {
      {"frames_in", "knotstream_frames_in_total", mt::counter, "Frames received from the source.",
       [](const cs& s) { return u(s.session.frames_in); }, false, &st::frames_in},
      {"frames_dropped", "knotstream_frames_dropped_total", mt::counter, "Session frames lost (DROP records).",
       [](const cs& s) { return u(s.session.frames_dropped); }, false, &st::frames_dropped},
      // The driver's own counters (the packet decoder's), not an interpretation of its messages.
      {"crc_errors", "knotstream_crc_errors_total", mt::counter, "Device packets with a good header and a bad CRC-32 (driver).",
       [](const cs& s) { return u(s.source.stream.packets.crc_failures); }, false, &st::crc_errors},
      {"device.frames_dropped", "knotstream_device_frames_dropped_total", mt::counter,
       "Frames the device's counter says never arrived (driver).",
       [](const cs& s) { return u(s.source.stream.frames_dropped); }, false, &st::device_frames_dropped},
      {"device.bytes_skipped", "knotstream_device_bytes_skipped_total", mt::counter, "Device bytes outside any packet (driver resync).",
       [](const cs& s) { return u(s.source.stream.packets.bytes_skipped); }, false, &st::bytes_skipped},
      {"device.header_errors", "knotstream_device_header_errors_total", mt::counter, "Device sync words with a bad header (driver).",
       [](const cs& s) { return u(s.source.stream.packets.header_errors); }, false, {}},
      {"device.malformed_frames", "knotstream_device_malformed_frames_total", mt::counter,
       "Device frame packets with a bad payload (driver).", [](const cs& s) { return u(s.source.stream.malformed_frames); }, false, {}},
      {"device.connects", "knotstream_device_connects_total", mt::counter, "Times the source connected.",
       [](const cs& s) { return u(s.source.connects); }, false, &st::source_connects},
      {"device.disconnects", "knotstream_device_disconnects_total", mt::counter, "Times the source went away.",
       [](const cs& s) { return u(s.source.disconnects); }, false, &st::source_disconnects},
      {"device.errors", "knotstream_device_errors_total", mt::counter, "Source errors reported.",
       [](const cs& s) { return u(s.source.errors); }, false, {}},
      {"host_overflow_frames", "knotstream_host_overflow_frames_total", mt::counter, "Frames dropped because the daemon fell behind.",
       [](const cs& s) { return u(s.daemon.host_overflow_frames); }, false, &st::host_overflow_frames},
      {"knots_out", "knotstream_knots_out_total", mt::counter, "Knots emitted by the codec.",
       [](const cs& s) { return u(s.session.knots); }, false, &st::knots},
      {"knot_records", "knotstream_knot_records_total", mt::counter, "KNOTS records emitted.",
       [](const cs& s) { return u(s.session.knot_records); }, false, {}},
      {"bytes_out", "knotstream_bytes_out_total", mt::counter, "Bytes written to clients.",
       [](const cs& s) { return u(s.daemon.bytes_out); }, false, &st::bytes_out},
      {"payload_bytes", "knotstream_payload_bytes_total", mt::counter, "Bytes of codec payload.",
       [](const cs& s) { return u(s.session.payload_bytes); }, false, {}},
      {"compression_ratio", "knotstream_compression_ratio", mt::gauge,
       "The payload ratio: raw float32 xyz of the session's final frames over its KNOTS payload bytes.",
       [](const cs& s) { return s.session.payload_ratio(); }, false, {}},
      {"error_bound_mm", "knotstream_error_bound_mm", mt::gauge, "The configured error bound (ErrLim), mm.",
       [](const cs& s) { return s.error_bound_mm; }, false, {}},
      {"max_error_mm", "knotstream_max_error_mm", mt::gauge,
       "Largest reconstruction error of any committed sample so far, mm (measured by the encoder with the decoder's arithmetic).",
       [](const cs& s) { return s.session.max_error_mm; }, false, &st::max_error_mm},
      {"clients", "knotstream_clients", mt::gauge, "Connected clients.", [](const cs& s) { return u(s.clients); }, false, &st::clients},
      {"clients_rejected", "knotstream_clients_rejected_total", mt::counter,
       "Clients refused (client limit at HELLO; no token and not loopback at connect).",
       [](const cs& s) { return u(s.daemon.clients_rejected); }, false, &st::clients_rejected},
      {"clients_dropped_slow", "knotstream_clients_dropped_slow_total", mt::counter, "Clients disconnected by the stall timeout.",
       [](const cs& s) { return u(s.daemon.clients_dropped_slow); }, false, &st::clients_dropped_slow},
      {"clients.handshaking", "knotstream_clients_handshaking", mt::gauge,
       "Connections in their handshake (no HELLO accepted yet).", [](const cs& s) { return u(s.handshaking); }, false, {}},
      {"handshakes_evicted", "knotstream_handshakes_evicted_total", mt::counter,
       "Connections closed in their handshake to make room for a new one (listen.max_handshaking, per address too).",
       [](const cs& s) { return u(s.daemon.handshakes_evicted); }, false, {}},
      {"sync_requests", "knotstream_sync_requests_total", mt::counter,
       "SYNC_REQUESTs honoured: the client's next SYNC went with its state (no SYNC is made for it).",
       [](const cs& s) { return u(s.daemon.sync_requests); }, false, {}},
      {"sync_requests_ignored", "knotstream_sync_requests_ignored_total", mt::counter,
       "SYNC_REQUESTs ignored: more than one per 100 ms from a client.",
       [](const cs& s) { return u(s.daemon.sync_requests_ignored); }, false, {}},
      {"session.records", "knotstream_session_records_total", mt::counter, "Session records numbered (the next seq).",
       [](const cs& s) { return u(s.session_records); }, false, &st::records},
      {"retention.bytes", "knotstream_retention_bytes", mt::gauge, "Bytes held in the in-memory retention log.",
       [](const cs& s) { return u(s.retention_bytes); }, false, {}},
      {"spool.healthy", "knotstream_spool_healthy", mt::gauge, "1 while the spool writes, 0 from a write error (disk full) until a write succeeds again.",
       [](const cs& s) { return s.spool == nullptr || s.spool->healthy ? 1.0 : 0.0; }, true, &st::spool_healthy},
      {"spool.bytes_written", "knotstream_spool_bytes_written_total", mt::counter, "Bytes written to the spool.",
       [](const cs& s) { return s.spool != nullptr ? u(s.spool->bytes_written) : 0.0; }, true, {}},
      {"spool.write_errors", "knotstream_spool_write_errors_total", mt::counter, "Spool write errors.",
       [](const cs& s) { return s.spool != nullptr ? u(s.spool->write_errors) : 0.0; }, true, {}},
      {"spool.records_lost", "knotstream_spool_records_lost_total", mt::counter, "Records that never reached the spool.",
       [](const cs& s) { return s.spool != nullptr ? u(s.spool->records_lost) : 0.0; }, true, {}},
      {"", "", mt::gauge, "", [](const cs& s) { return s.session_ended ? 1.0 : 0.0; }, false, &st::session_ended},
  };
  return table;
}

// Values as Prometheus reads them: integers exactly, others in the shortest form that reads back
// the same double.
std::string number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::array<char, 64> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return {buf.data(), r.ptr};
}

struct client_row {
  std::string_view stats_name;
  std::string_view prometheus_name;  // empty: STATS only
  metric_type type;
  std::string_view help;
  double (*stats)(const client_values&);
  double (*prometheus)(const client_values&);
};

const std::array<client_row, 6>& client_rows() {
  using cv = client_values;
  static const std::array<client_row, 6> table = {{
      {"client.queue_depth", "knotstream_client_queue_bytes", mt::gauge, "Bytes a client is behind the session.",
       [](const cv& c) { return u(c.queue_bytes); }, [](const cv& c) { return u(c.queue_bytes); }},
      {"client.lag_ms", "knotstream_client_lag_seconds", mt::gauge, "How old the next record a client gets is.",
       [](const cv& c) { return c.lag_ms; }, [](const cv& c) { return c.lag_ms / 1000.0; }},
      {"client.skipped", "knotstream_client_skipped_records_total", mt::counter, "Records a client was told it skipped.",
       [](const cv& c) { return u(c.skipped); }, [](const cv& c) { return u(c.skipped); }},
      {"client.bytes_out", "", mt::counter, "", [](const cv& c) { return u(c.bytes_out); }, nullptr},
      {"client.latency_ms", "", mt::gauge, "", [](const cv& c) { return c.latency_ms; }, nullptr},
      {"client.next_seq", "", mt::gauge, "", [](const cv& c) { return u(c.next_seq); }, nullptr},
  }};
  return table;
}

struct histogram_row {
  std::string_view stats_prefix;
  std::string_view prometheus_name;
  std::string_view help;
  const latency_histogram& (*get)(const latency_sources&);
};

const std::array<histogram_row, 2>& histogram_rows() {
  static const std::array<histogram_row, 2> table = {{
      {"processing", "knotstream_processing_seconds", "Frame arrival to its records in the log (frames that made records).",
       [](const latency_sources& l) -> const latency_histogram& { return l.processing; }},
      {"delivery", "knotstream_delivery_seconds", "Record logged to written to a client socket.",
       [](const latency_sources& l) -> const latency_histogram& { return l.delivery; }},
  }};
  return table;
}

const char* type_name(metric_type t) { return t == metric_type::counter ? "counter" : "gauge"; }

void header(std::string& o, std::string_view name, std::string_view type, std::string_view help) {
  o.append("# HELP ").append(name).append(" ").append(help).append("\n# TYPE ").append(name).append(" ").append(type).append("\n");
}

}  // namespace

std::span<const counter_row> counter_table() { return rows(); }

protocol::stats render_stats(const counter_sources& s, const latency_sources& l, const client_values* client) {
  protocol::stats out;
  const auto add = [&](std::string name, double v) {
    if (std::isnan(v)) v = 0;
    out.entries.push_back({std::move(name), v});
  };
  for (const auto& r : rows()) {
    if (!r.stats_name.empty()) add(std::string(r.stats_name), r.get(s));
  }
  for (const auto& h : histogram_rows()) {
    const auto& hist = h.get(l);
    add(std::string(h.stats_prefix) + "_us_p50", hist.quantile_us(0.5));
    add(std::string(h.stats_prefix) + "_us_p99", hist.quantile_us(0.99));
    add(std::string(h.stats_prefix) + "_us_max", hist.max_us());
  }
  if (client != nullptr) {
    for (const auto& r : client_rows()) add(std::string(r.stats_name), r.stats(*client));
  }
  return out;
}

std::string render_prometheus(const counter_sources& s, const latency_sources& l, std::span<const client_values> clients) {
  std::string o;
  for (const auto& r : rows()) {
    if (r.prometheus_name.empty() || (r.needs_spool && s.spool == nullptr)) continue;
    header(o, r.prometheus_name, type_name(r.type), r.help);
    o.append(r.prometheus_name).append(" ").append(number(r.get(s))).append("\n");
  }
  for (const auto& h : histogram_rows()) {
    const auto& hist = h.get(l);
    header(o, h.prometheus_name, "summary", h.help);
    for (const double q : {0.5, 0.99}) {
      o.append(h.prometheus_name).append("{quantile=\"").append(number(q)).append("\"} ");
      o.append(number(hist.quantile_us(q) / 1e6)).append("\n");
    }
    o.append(h.prometheus_name).append("_count ").append(std::to_string(hist.count())).append("\n");
  }
  for (const auto& r : client_rows()) {
    if (r.prometheus_name.empty()) continue;
    header(o, r.prometheus_name, type_name(r.type), r.help);
    for (const auto& c : clients) {
      o.append(r.prometheus_name).append("{client=\"").append(std::to_string(c.id)).append("\"} ");
      o.append(number(r.prometheus(c))).append("\n");
    }
  }
  return o;
}

server_totals render_totals(const counter_sources& s) {
  server_totals t;
  for (const auto& r : rows()) {
    std::visit(
        [&](auto field) {
          using F = decltype(field);
          if constexpr (std::is_same_v<F, std::uint64_t server_totals::*>) t.*field = static_cast<std::uint64_t>(r.get(s));
          else if constexpr (std::is_same_v<F, double server_totals::*>) t.*field = r.get(s);
          else if constexpr (std::is_same_v<F, bool server_totals::*>) t.*field = r.get(s) != 0;
        },
        r.total);
  }
  return t;
}

}  // namespace knotstream::daemon
