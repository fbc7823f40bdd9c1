// The counter table: every counter once, rendered into STATS, the Prometheus text and totals()
// alike, and documented (docs/protocol.md §4.11 for STATS names, docs/operations.md for metrics).
#include "knotstream/daemon/counters.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace knotstream::daemon {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every input a distinct value, so a row reading the wrong one shows.
struct fixture {
  session::session_counters pipeline;
  drivers::source_stats source;
  daemon_counters daemon;
  spool_status spool;
  latency_histogram processing, delivery;

  fixture() {
    pipeline.frames_in = 123'456'789;  // above 10^6: printed exactly, not as 1.23457e+08
    pipeline.frames_dropped = 2;
    pipeline.knots = 3;
    pipeline.knot_records = 4;
    pipeline.payload_bytes = 1000;
    pipeline.raw_bytes = 14'500;
    pipeline.max_error_mm = 0.25;
    source.stream.packets.crc_failures = 5;
    source.stream.frames_dropped = 6;
    source.stream.packets.bytes_skipped = 7;
    source.stream.packets.header_errors = 8;
    source.stream.malformed_frames = 9;
    source.connects = 10;
    source.disconnects = 11;
    source.errors = 12;
    daemon.host_overflow_frames = 13;
    daemon.clients_rejected = 14;
    daemon.clients_dropped_slow = 15;
    daemon.bytes_out = 16;
    spool.healthy = false;
    spool.bytes_written = 17;
    spool.write_errors = 18;
    spool.records_lost = 19;
    processing.add_ns(50'000);
    delivery.add_ns(2'000'000);
  }
  [[nodiscard]] counter_sources sources(bool with_spool) const {
    return counter_sources{pipeline, source, daemon, with_spool ? &spool : nullptr, 5.0, 20, 21, 22, true};
  }
  [[nodiscard]] latency_sources latencies() const { return {processing, delivery}; }
};

std::map<std::string, double> entries(const protocol::stats& s) {
  std::map<std::string, double> m;
  for (const auto& e : s.entries) {
    EXPECT_TRUE(m.emplace(e.name, e.value).second) << "twice: " << e.name;
  }
  return m;
}

TEST(Counters, TableNamesEachCounterOnce) {
  std::set<std::string_view> stats, prometheus;
  for (const auto& r : counter_table()) {
    ASSERT_NE(r.get, nullptr);
    if (!r.stats_name.empty()) {
      EXPECT_TRUE(stats.insert(r.stats_name).second) << r.stats_name;
    }
    if (r.prometheus_name.empty()) continue;
    EXPECT_TRUE(prometheus.insert(r.prometheus_name).second) << r.prometheus_name;
    EXPECT_EQ(r.prometheus_name.rfind("knotstream_", 0), 0u) << r.prometheus_name;
    EXPECT_FALSE(r.help.empty()) << r.prometheus_name;
    const bool total = r.prometheus_name.ends_with("_total");
    EXPECT_EQ(total, r.type == metric_type::counter) << r.prometheus_name;
    // What Prometheus shows, STATS shows too (and the other way round, but for totals()-only rows).
    EXPECT_FALSE(r.stats_name.empty()) << r.prometheus_name;
  }
}

TEST(Counters, StatsPrometheusAndTotalsShowTheSameValues) {
  const fixture f;
  const auto s = f.sources(true);
  const auto stats = entries(render_stats(s, f.latencies(), nullptr));
  const auto text = render_prometheus(s, f.latencies(), {});
  for (const auto& r : counter_table()) {
    const double v = r.get(s);
    if (!r.stats_name.empty()) {
      ASSERT_TRUE(stats.count(std::string(r.stats_name))) << r.stats_name;
      EXPECT_DOUBLE_EQ(stats.at(std::string(r.stats_name)), v) << r.stats_name;
    }
    if (!r.prometheus_name.empty()) {
      EXPECT_NE(text.find("# TYPE " + std::string(r.prometheus_name) + (r.type == metric_type::counter ? " counter\n" : " gauge\n")),
                std::string::npos)
          << r.prometheus_name;
    }
  }
  // The counters that were exported nowhere, or only in one output, before the table.
  EXPECT_EQ(stats.at("clients_rejected"), 14);
  EXPECT_EQ(stats.at("clients_dropped_slow"), 15);
  EXPECT_EQ(stats.at("spool.records_lost"), 19);
  EXPECT_EQ(stats.at("spool.write_errors"), 18);
  EXPECT_EQ(stats.at("spool.bytes_written"), 17);
  EXPECT_EQ(stats.at("spool.healthy"), 0);
  EXPECT_EQ(stats.at("retention.bytes"), 22);
  EXPECT_EQ(stats.at("device.header_errors"), 8);
  EXPECT_DOUBLE_EQ(stats.at("compression_ratio"), 14.5);
  EXPECT_EQ(stats.at("processing_us_max"), 50);
  EXPECT_EQ(stats.at("delivery_us_max"), 2000);
  EXPECT_NE(text.find("\nknotstream_clients_rejected_total 14\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nknotstream_session_records_total 21\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nknotstream_frames_in_total 123456789\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nknotstream_compression_ratio 14.5\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nknotstream_spool_records_lost_total 19\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nknotstream_processing_seconds_count 1\n"), std::string::npos) << text;

  const auto t = render_totals(s);
  EXPECT_EQ(t.frames_in, 123'456'789u);
  EXPECT_EQ(t.frames_dropped, 2u);
  EXPECT_EQ(t.crc_errors, 5u);
  EXPECT_EQ(t.device_frames_dropped, 6u);
  EXPECT_EQ(t.bytes_skipped, 7u);
  EXPECT_EQ(t.source_connects, 10u);
  EXPECT_EQ(t.source_disconnects, 11u);
  EXPECT_EQ(t.host_overflow_frames, 13u);
  EXPECT_EQ(t.clients_rejected, 14u);
  EXPECT_EQ(t.clients_dropped_slow, 15u);
  EXPECT_EQ(t.bytes_out, 16u);
  EXPECT_EQ(t.clients, 20u);
  EXPECT_EQ(t.records, 21u);
  EXPECT_EQ(t.knots, 3u);
  EXPECT_DOUBLE_EQ(t.max_error_mm, 0.25);
  EXPECT_TRUE(t.session_ended);
  EXPECT_FALSE(t.spool_healthy);
}

TEST(Counters, WithoutASpoolPrometheusLeavesTheSpoolOutAndStatsSaysHealthy) {
  const fixture f;
  const auto s = f.sources(false);
  const auto text = render_prometheus(s, f.latencies(), {});
  EXPECT_EQ(text.find("knotstream_spool_"), std::string::npos) << text;
  const auto stats = entries(render_stats(s, f.latencies(), nullptr));
  EXPECT_EQ(stats.at("spool.healthy"), 1);
  EXPECT_EQ(stats.at("spool.records_lost"), 0);
  EXPECT_TRUE(render_totals(s).spool_healthy);
}

TEST(Counters, ClientCountersInStatsForThatClientAndPerClientMetrics) {
  const fixture f;
  const auto s = f.sources(false);
  const client_values a{3, 4096, 250.0, 7, 9000, 350.0, 42};
  const client_values b{8, 0, 0.0, 0, 0, 100.0, 43};
  const auto stats = entries(render_stats(s, f.latencies(), &a));
  EXPECT_EQ(stats.at("client.queue_depth"), 4096);
  EXPECT_EQ(stats.at("client.lag_ms"), 250);
  EXPECT_EQ(stats.at("client.skipped"), 7);
  EXPECT_EQ(stats.at("client.bytes_out"), 9000);
  EXPECT_EQ(stats.at("client.latency_ms"), 350);
  EXPECT_EQ(stats.at("client.next_seq"), 42);
  EXPECT_EQ(entries(render_stats(s, f.latencies(), nullptr)).count("client.lag_ms"), 0u);
  const std::vector<client_values> both{a, b};
  const auto text = render_prometheus(s, f.latencies(), both);
  EXPECT_NE(text.find("knotstream_client_queue_bytes{client=\"3\"} 4096\n"), std::string::npos) << text;
  EXPECT_NE(text.find("knotstream_client_lag_seconds{client=\"3\"} 0.25\n"), std::string::npos) << text;
  EXPECT_NE(text.find("knotstream_client_skipped_records_total{client=\"3\"} 7\n"), std::string::npos) << text;
  EXPECT_NE(text.find("knotstream_client_queue_bytes{client=\"8\"} 0\n"), std::string::npos) << text;
}

TEST(Counters, NaNIsZeroInStatsAndNaNInPrometheus) {
  fixture f;
  f.pipeline.max_error_mm = std::nan("");
  const auto s = f.sources(false);
  EXPECT_EQ(entries(render_stats(s, f.latencies(), nullptr)).at("max_error_mm"), 0);
  EXPECT_NE(render_prometheus(s, f.latencies(), {}).find("\nknotstream_max_error_mm NaN\n"), std::string::npos);
}

TEST(Counters, EveryNameIsDocumented) {
  const auto protocol_md = read_text(KNOTSTREAM_DOCS_DIR "/protocol.md");
  const auto operations_md = read_text(KNOTSTREAM_DOCS_DIR "/operations.md");
  ASSERT_FALSE(protocol_md.empty());
  ASSERT_FALSE(operations_md.empty());
  for (const auto& r : counter_table()) {
    if (!r.stats_name.empty()) {
      EXPECT_NE(protocol_md.find("`" + std::string(r.stats_name) + "`"), std::string::npos) << r.stats_name << " (protocol.md §4.11)";
      EXPECT_NE(operations_md.find("`" + std::string(r.stats_name) + "`"), std::string::npos) << r.stats_name << " (operations.md)";
    }
    if (!r.prometheus_name.empty()) {
      EXPECT_NE(operations_md.find("`" + std::string(r.prometheus_name) + "`"), std::string::npos) << r.prometheus_name;
    }
  }
}

}  // namespace
}  // namespace knotstream::daemon
