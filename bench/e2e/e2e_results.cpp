// e2e_bench's figures: latency, wire, integrity and resource figures from what the clients and
// /proc observed, written as result.json and two SVG plots, and printed (docs/performance.md).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "e2e_run.hpp"
#include "report.hpp"

namespace knotstream::bench {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      return c == std::string::npos ? line : line.substr(c + 2);
    }
  }
  return "unknown";
}

// The replay schedule: frame k (from the first) is due at t0 + k / rate. The same arithmetic as
// the daemon's replay source (daemon/src/replay_source.cpp).
std::int64_t schedule_offset_ns(std::uint64_t k, double rate) {
  return static_cast<std::int64_t>(double(k) * 1e9 / rate);
}

// Least-squares slope of y over x (0 with fewer than two points).
double slope(const std::vector<std::pair<double, double>>& p) {
  if (p.size() < 2) return 0;
  double mx = 0, my = 0;
  for (const auto& [x, y] : p) mx += x, my += y;
  mx /= double(p.size());
  my /= double(p.size());
  double sxy = 0, sxx = 0;
  for (const auto& [x, y] : p) sxy += (x - mx) * (y - my), sxx += (x - mx) * (x - mx);
  return sxx > 0 ? sxy / sxx : 0;
}

// ---- figures -----------------------------------------------------------------------------------

// Latency, wire and integrity figures over the window, from every client's observations.
struct client_figures {
  std::vector<double> hold_us, total_us, proc_us, recv_us, decode_us, service_us, lateness_us;
  check_totals sum;
  std::uint64_t convention = 0, decode_errors = 0, skipped_live = 0, skipped_expired = 0,
                skipped_late = 0;
  json per_client = json::array();
  std::vector<double> wire_Bps;  // reading clients, sorted
  double window_s = 0;
  double raw_Bps = 0;
  std::uint64_t frames_in_window_min = 0;
  const e2e_client* any = nullptr;  // a reading client that received the DESCRIPTOR
};

client_figures client_observations(const client_fleet& f, const window_marks& w,
                                   const trajectory& ref_t) {
  client_figures r;
  const auto& clients = f.clients;
  for (std::size_t i = 0; i < clients.size(); ++i) {
    if (!f.is_stalled[i] && clients[i]->rate_hz() > 0) r.any = clients[i].get();
  }
  if (r.any == nullptr) throw std::runtime_error("no client received a DESCRIPTOR");
  const double rate = r.any->rate_hz();
  const std::uint64_t base = r.any->first_frame();
  // The replay's t0: every TIME stamp is the schedule plus the replay thread's wake-up lateness
  // (>= 0), so the smallest (stamp - offset) is the closest estimate of the schedule's origin.
  std::map<std::uint64_t, std::int64_t> time_stamps;
  for (const auto& c : clients) {
    for (const auto& t : c->times()) time_stamps[t.frame] = t.host_ns;
  }
  if (time_stamps.empty()) throw std::runtime_error("no TIME record was received");
  std::int64_t t0 = INT64_MAX;
  for (const auto& [fr, ns] : time_stamps)
    t0 = std::min(t0, ns - schedule_offset_ns(fr - base, rate));
  const auto sched = [&](std::uint64_t fr) { return t0 + schedule_offset_ns(fr - base, rate); };
  for (const auto& [fr, ns] : time_stamps) {
    if (ns >= w.w0 && ns <= w.w1_actual) r.lateness_us.push_back(double(ns - sched(fr)) / 1e3);
  }

  r.window_s = double(w.w1_actual - w.w0) / 1e9;
  r.raw_Bps = rate * double(ref_t.marker_count()) * 12.0;
  r.frames_in_window_min = UINT64_MAX;
  for (std::size_t i = 0; i < clients.size(); ++i) {
    const auto& c = *clients[i];
    std::uint64_t frames_in_window = 0;
    std::vector<double> cproc;
    if (!f.is_stalled[i]) {
      for (const auto& b : c.batches()) {
        const std::int64_t te = sched(b.emitted_at);
        if (b.count == 0 || b.final_flush || te < w.w0 || te > w.w1_actual) continue;
        r.proc_us.push_back(double(b.decoded_ns - te) / 1e3);
        cproc.push_back(r.proc_us.back());
        r.recv_us.push_back(double(b.received_ns - te) / 1e3);
        r.decode_us.push_back(double(b.decoded_ns - b.received_ns) / 1e3);
        r.service_us.push_back(double(b.decoded_ns - b.started_ns) / 1e3);
        for (std::uint64_t fr = b.first; fr < b.first + b.count; ++fr) {
          r.hold_us.push_back(double(te - sched(fr)) / 1e3);
          r.total_us.push_back(double(b.decoded_ns - sched(fr)) / 1e3);
        }
        frames_in_window += b.count;
      }
      r.frames_in_window_min = std::min(r.frames_in_window_min, frames_in_window);
      r.wire_Bps.push_back(double(w.bytes1[i] - w.bytes0[i]) / r.window_s);
    }
    const auto& k = c.check();
    r.sum.frames += k.frames;
    r.sum.samples += k.samples;
    r.sum.violations += k.violations;
    r.sum.validity_mismatches += k.validity_mismatches;
    r.sum.frames_out_of_order += k.frames_out_of_order;
    r.sum.max_error_mm = std::max(r.sum.max_error_mm, k.max_error_mm);
    r.convention += c.convention_mismatches();
    r.decode_errors += c.decode_errors();
    r.skipped_live += c.skipped_records(protocol::skip_reason::live_policy);
    r.skipped_expired += c.skipped_records(protocol::skip_reason::expired);
    r.skipped_late += c.skipped_records(protocol::skip_reason::late_join);
    json st = json::object();
    for (const auto& [n, v] : c.last_stats()) st[n] = v;
    const auto d = summarize(cproc);
    r.per_client.push_back(
        {{"name", c.name()},
         {"delivery", f.is_recorder[i] ? "record" : "live"},
         {"stalled", bool(f.is_stalled[i])},
         {"connects", c.connects()},
         {"records", c.records()},
         {"frames_decoded", k.frames},
         {"frames_in_window", frames_in_window},
         {"violations", k.violations},
         {"validity_mismatches", k.validity_mismatches},
         {"frames_out_of_order", k.frames_out_of_order},
         {"max_error_mm", k.max_error_mm},
         {"skipped",
          {{"live_policy", c.skipped_records(protocol::skip_reason::live_policy)},
           {"expired", c.skipped_records(protocol::skip_reason::expired)},
           {"late_join", c.skipped_records(protocol::skip_reason::late_join)}}},
         {"drop_frames", c.drop_frames()},
         {"wire_bytes_per_s", f.is_stalled[i] ? 0.0 : double(w.bytes1[i] - w.bytes0[i]) / r.window_s},
         {"processing_transport_ms_p99", d.p99 / 1e3},
         {"processing_transport_ms_max", d.max / 1e3},
         {"stats", st}});
  }
  if (r.frames_in_window_min == UINT64_MAX) r.frames_in_window_min = 0;
  std::sort(r.wire_Bps.begin(), r.wire_Bps.end());
  return r;
}

// Daemon CPU and memory over the window.
struct resource_figures {
  double cpu_pct = 0;  // of one core
  std::vector<std::pair<double, double>> rss_pts;  // (t_s, KiB) inside the window
  std::uint64_t rss_max = 0;
  json sample_rows = json::array();
  double bench_cpu_pct = 0;  // this process, of one core
};

resource_figures daemon_resources(const std::vector<proc_sample>& samples, const window_marks& w) {
  resource_figures r;
  const auto& p0 = w.p0;
  const auto& p1 = w.p1;
  r.cpu_pct = p0 && p1 ? 100.0 * ((p1->cpu_user_s + p1->cpu_sys_s) - (p0->cpu_user_s + p0->cpu_sys_s)) /
                             (p1->t_s - p0->t_s)
                       : 0.0;
  for (const auto& s : samples) {
    if (p0 && p1 && s.t_s >= p0->t_s && s.t_s <= p1->t_s) {
      r.rss_pts.emplace_back(s.t_s, double(s.rss_kib));
      r.rss_max = std::max(r.rss_max, s.rss_kib);
    }
  }
  for (const auto& s : samples)
    r.sample_rows.push_back({s.t_s, s.cpu_user_s, s.cpu_sys_s, s.rss_kib, s.threads});
  const auto& self0 = w.self0;
  const auto& self1 = w.self1;
  r.bench_cpu_pct = self0 && self1 && p1 && p0 ? 100.0 *
                                                     (self1->cpu_user_s + self1->cpu_sys_s -
                                                      self0->cpu_user_s - self0->cpu_sys_s) /
                                                     (p1->t_s - p0->t_s)
                                               : 0.0;
  return r;
}

// STATS of the first client that answered (the session counters are the same for every client).
json session_stats(const client_fleet& f) {
  json stats = json::object();
  for (std::size_t i = 0; i < f.clients.size(); ++i) {
    if (f.is_stalled[i] || f.clients[i]->last_stats().empty()) continue;
    for (const auto& [n, v] : f.clients[i]->last_stats()) {
      if (n.rfind("client.", 0) != 0) stats[n] = v;
    }
    break;
  }
  return stats;
}

// Everything the result, the plots and the printed summary are made of.
struct run_figures {
  const options& o;
  const scenario_recording& rec;
  const daemon_setup& daemon;
  std::size_t client_threads = 0;
  std::size_t decode_threads = 0;
  const run_outcome& outcome;
  const window_marks& window;
  const client_figures& clients;
  const resource_figures& resources;
  json stats;
  const std::vector<proc_sample>& samples;
};

double wire_median(const client_figures& c) { return c.wire_Bps.empty() ? 0 : c.wire_Bps[c.wire_Bps.size() / 2]; }
double wire_max(const client_figures& c) { return c.wire_Bps.empty() ? 0 : c.wire_Bps.back(); }
bool integrity_ok(const client_figures& c) {
  return c.sum.violations == 0 && c.sum.validity_mismatches == 0 && c.decode_errors == 0 && c.convention == 0;
}

// The log-scale latency histograms (µs) of the plot and the result.
struct latency_histograms {
  log_histogram hold, proc, total;
};
latency_histograms make_histograms(const client_figures& c) {
  return {make_log_histogram(c.hold_us, 10, 1e7, 10), make_log_histogram(c.proc_us, 10, 1e7, 10),
          make_log_histogram(c.total_us, 10, 1e7, 10)};
}

json labels_json(const std::vector<std::string>& labels) {
  json j = json::object();
  for (const auto& l : labels) {
    const auto eq = l.find('=');
    if (eq == std::string::npos)
      j[l] = true;
    else
      j[l.substr(0, eq)] = l.substr(eq + 1);
  }
  return j;
}

json recording_json(const options& o, const scenario_recording& rec) {
  const trajectory& ref_t = rec.reference;
  json sources_j = json::array();
  for (std::size_t s = 0; s < rec.sources.size(); ++s) {
    std::size_t used = 0;
    for (const auto& ch : rec.tiled.channels) used += ch.source == s ? 1 : 0;
    sources_j.push_back({{"file", o.sources[s]},
                         {"rate_hz", rec.sources[s].recording.rate_hz},
                         {"markers", rec.sources[s].recording.marker_count()},
                         {"channels_used", used}});
  }
  return {{"markers", ref_t.marker_count()},
          {"rate_hz", ref_t.rate_hz},
          {"frames", ref_t.frames},
          {"period_s", double(ref_t.frames) / ref_t.rate_hz},
          {"valid_samples", rec.valid_samples},
          {"window_s", o.window_s},
          {"sources", sources_j}};
}

json make_result(const run_figures& r, const latency_histograms& h) {
  const options& o = r.o;
  const client_figures& c = r.clients;
  const resource_figures& res = r.resources;
  const auto& p0 = r.window.p0;
  const auto& p1 = r.window.p1;
  const auto to_ms = [](distribution d) {
    d.p50 /= 1e3, d.p99 /= 1e3, d.p999 /= 1e3, d.max /= 1e3, d.mean /= 1e3;
    return to_json(d);
  };
  const auto dproc = summarize(c.proc_us);
  const double frames_dropped = r.stats.value("frames_dropped", 0.0);
  const double wmed = wire_median(c), wmax = wire_max(c);
  json result = {{"scenario", o.scenario},
                 {"config",
                  {{"rate_hz", o.rate_hz},
                   {"markers", o.markers},
                   {"clients", o.clients},
                   {"stalled_clients", o.stalled},
                   {"duration_s", o.duration_s},
                   {"warmup_s", o.warmup_s},
                   {"error_bound_mm", o.error_bound_mm},
                   {"max_latency_ms", o.max_latency_ms},
                   {"batch_interval_ms", o.batch_interval_ms},
                   {"stall_after_s", o.stall_after_s},
                   {"client_threads", r.client_threads},
                   {"decode_threads", r.decode_threads},
                   {"daemon_cpu", r.daemon.cpu},
                   {"source", "knotstreamd replay source (paced, looping) of recording.c3d"},
                   {"daemon_args", r.daemon.args}}},
                 {"machine",
                  {{"cpu_model", cpu_model()},
                   {"nproc", r.daemon.ncpu},
                   {"loadavg_begin", r.outcome.load_begin},
                   {"loadavg_end", r.outcome.load_end}}},
                 {"labels", labels_json(o.labels)},
                 {"recording", recording_json(o, r.rec)},
                 {"window_s", c.window_s},
                 {"latency_ms",
                  {{"algorithmic_hold", to_ms(summarize(c.hold_us))},
                   {"processing_transport", to_ms(dproc)},
                   {"processing_transport_receive", to_ms(summarize(c.recv_us))},
                   {"processing_transport_decode", to_ms(summarize(c.decode_us))},
                   {"client_decode_service", to_ms(summarize(c.service_us))},
                   {"total", to_ms(summarize(c.total_us))},
                   {"source_lateness", to_ms(summarize(c.lateness_us))},
                   {"codec_max_latency_frames", c.any->latency_frames()},
                   {"codec_batch_frames", c.any->batch_frames()}}},
                 {"histograms_us",
                  {{"algorithmic_hold", to_json(h.hold)},
                   {"processing_transport", to_json(h.proc)},
                   {"total", to_json(h.total)}}},
                 {"daemon",
                  {{"cpu_percent_of_one_core", res.cpu_pct},
                   {"rss_kib_begin", p0 ? p0->rss_kib : 0},
                   {"rss_kib_end", p1 ? p1->rss_kib : 0},
                   {"rss_kib_max", res.rss_max},
                   {"rss_slope_kib_per_s", slope(res.rss_pts)},
                   {"exit_status", r.outcome.daemon_exit},
                   {"clients_disconnected_by_stall_timeout", r.outcome.stall_disconnects},
                   {"benchmark_process_cpu_percent_of_one_core", res.bench_cpu_pct},
                   {"samples_columns", {"t_s", "cpu_user_s", "cpu_sys_s", "rss_kib", "threads"}},
                   {"samples", res.sample_rows}}},
                 {"wire",
                  {{"raw_float32_bytes_per_s", c.raw_Bps},
                   {"per_client_bytes_per_s_median", wmed},
                   {"per_client_bytes_per_s_max", wmax},
                   {"live_ratio_median", wmed > 0 ? c.raw_Bps / wmed : 0.0},
                   {"live_ratio_worst", wmax > 0 ? c.raw_Bps / wmax : 0.0}}},
                 {"integrity",
                  {{"frames_decoded", c.sum.frames},
                   {"samples_checked", c.sum.samples},
                   {"violations", c.sum.violations},
                   {"validity_mismatches", c.sum.validity_mismatches},
                   {"frames_out_of_order", c.sum.frames_out_of_order},
                   {"max_error_mm", c.sum.max_error_mm},
                   {"decode_errors", c.decode_errors},
                   {"emission_frame_mismatches", c.convention},
                   {"frames_dropped", frames_dropped},
                   {"records_skipped",
                    {{"live_policy", c.skipped_live},
                     {"expired", c.skipped_expired},
                     {"late_join", c.skipped_late}}},
                   {"min_frames_in_window_per_reading_client", c.frames_in_window_min}}},
                 {"stats", r.stats},
                 {"clients", c.per_client}};
  result["goals"] = {{"zero_frames_dropped", frames_dropped == 0},
                     {"zero_violations", c.sum.violations == 0 && c.sum.validity_mismatches == 0},
                     {"processing_transport_p99_below_1ms", dproc.p99 < 1000.0},
                     {"daemon_cpu_below_25_percent", res.cpu_pct < 25.0},
                     {"wire_25x_below_raw", wmax > 0 && c.raw_Bps / wmax >= 25.0}};
  return result;
}

// result.json, latency.svg and resources.svg into out.
void write_outputs(const run_figures& r, const latency_histograms& h, const fs::path& out) {
  const options& o = r.o;
  write_file(out / "result.json", make_result(r, h).dump(2) + "\n");
  char title[256];
  std::snprintf(title, sizeof title, "%s: %g Hz x %zu markers x %zu clients, latency per frame",
                o.scenario.c_str(), o.rate_hz, o.markers, o.clients);
  write_file(out / "latency.svg",
             histogram_svg(title, "latency",
                           {{"algorithmic hold", &h.hold},
                            {"processing + transport (per batch)", &h.proc},
                            {"total", &h.total}},
                           {{1000.0, "1 ms"}, {o.max_latency_ms * 1000.0, "max_latency"}}));
  std::snprintf(title, sizeof title, "%s: knotstreamd memory and CPU", o.scenario.c_str());
  write_file(out / "resources.svg", resources_svg(title, r.samples, r.window.p0 ? r.window.p0->t_s : 0,
                                                  r.window.p1 ? r.window.p1->t_s : 0));
}

// The summary on stdout, ending with the Markdown row run_e2e.sh collects (docs/performance.md's
// table).
void print_summary(const run_figures& r, const fs::path& out) {
  const options& o = r.o;
  const client_figures& c = r.clients;
  const resource_figures& res = r.resources;
  const auto& p0 = r.window.p0;
  const auto& p1 = r.window.p1;
  const auto dproc = summarize(c.proc_us);
  const double frames_dropped = r.stats.value("frames_dropped", 0.0);
  const double wmed = wire_median(c), wmax = wire_max(c);
  std::printf("%s: %g Hz x %zu markers x %zu clients (%zu stalled), %.1f s window; load %s -> %s\n",
              o.scenario.c_str(), o.rate_hz, o.markers, o.clients, o.stalled, c.window_s,
              r.outcome.load_begin.c_str(), r.outcome.load_end.c_str());
  std::printf("  hold ms          p50 %.3f p99 %.3f p99.9 %.3f max %.3f\n",
              summarize(c.hold_us).p50 / 1e3, summarize(c.hold_us).p99 / 1e3,
              summarize(c.hold_us).p999 / 1e3, summarize(c.hold_us).max / 1e3);
  std::printf("  proc+transport ms p50 %.3f p99 %.3f p99.9 %.3f max %.3f (%llu batches)\n",
              dproc.p50 / 1e3, dproc.p99 / 1e3, dproc.p999 / 1e3, dproc.max / 1e3,
              static_cast<unsigned long long>(dproc.count));
  std::printf(
      "    of which to the client's receipt p50 %.3f p99 %.3f; decode queue+service p50 %.3f p99 "
      "%.3f; service alone p50 %.3f p99 %.3f\n",
      summarize(c.recv_us).p50 / 1e3, summarize(c.recv_us).p99 / 1e3, summarize(c.decode_us).p50 / 1e3,
      summarize(c.decode_us).p99 / 1e3, summarize(c.service_us).p50 / 1e3,
      summarize(c.service_us).p99 / 1e3);
  std::printf("  source lateness ms p50 %.3f max %.3f (%zu TIME stamps)\n",
              summarize(c.lateness_us).p50 / 1e3, summarize(c.lateness_us).max / 1e3,
              c.lateness_us.size());
  std::printf(
      "  daemon's STATS (whole session): processing (arrival -> logged) us p50 %.0f p99 %.0f max %.0f; "
      "delivery (logged -> written) us p50 %.0f p99 %.0f max %.0f\n",
      r.stats.value("processing_us_p50", 0.0), r.stats.value("processing_us_p99", 0.0),
      r.stats.value("processing_us_max", 0.0), r.stats.value("delivery_us_p50", 0.0),
      r.stats.value("delivery_us_p99", 0.0), r.stats.value("delivery_us_max", 0.0));
  std::printf("  daemon CPU %.1f%% of a core, RSS %llu -> %llu KiB (slope %.1f KiB/s)\n", res.cpu_pct,
              static_cast<unsigned long long>(p0 ? p0->rss_kib : 0),
              static_cast<unsigned long long>(p1 ? p1->rss_kib : 0), slope(res.rss_pts));
  std::printf("  wire per client %.0f B/s (max %.0f) vs raw %.0f B/s: ratio %.1f (worst %.1f)\n",
              wmed, wmax, c.raw_Bps, wmed > 0 ? c.raw_Bps / wmed : 0.0,
              wmax > 0 ? c.raw_Bps / wmax : 0.0);
  std::printf(
      "  frames dropped %.0f, skipped live %llu expired %llu; %llu frames / %llu samples checked: "
      "%llu violations, "
      "%llu validity mismatches, max error %.3f mm (bound %g)\n",
      frames_dropped, static_cast<unsigned long long>(c.skipped_live),
      static_cast<unsigned long long>(c.skipped_expired), static_cast<unsigned long long>(c.sum.frames),
      static_cast<unsigned long long>(c.sum.samples), static_cast<unsigned long long>(c.sum.violations),
      static_cast<unsigned long long>(c.sum.validity_mismatches), c.sum.max_error_mm, o.error_bound_mm);
  if (o.stalled > 0) {
    std::printf("  stalled clients: %zu; disconnected by the daemon's stall timeout: %llu\n",
                o.stalled, static_cast<unsigned long long>(r.outcome.stall_disconnects));
  }
  std::printf("  wrote %s\n", (out / "result.json").c_str());
  const auto dh = summarize(c.hold_us);
  const auto drecv = summarize(c.recv_us);
  std::printf(
      "| %s | %g Hz × %zu × %zu%s | %.1f / %.1f | %.2f / %.2f / %.2f / %.2f | %.2f / %.2f | %.1f | "
      "%.0f | %.1f→%.1f | "
      "%.0f (%.0f×) | %.0f | %llu live, %llu expired | %llu | %.2f |\n",
      o.scenario.c_str(), o.rate_hz, o.markers, o.clients,
      o.stalled ? (" (" + std::to_string(o.stalled) + " stalled)").c_str() : "", dh.p50 / 1e3,
      dh.p99 / 1e3, dproc.p50 / 1e3, dproc.p99 / 1e3, dproc.p999 / 1e3, dproc.max / 1e3,
      drecv.p50 / 1e3, drecv.p99 / 1e3, res.cpu_pct, res.bench_cpu_pct, double(p0 ? p0->rss_kib : 0) / 1024.0,
      double(p1 ? p1->rss_kib : 0) / 1024.0, wmax, wmax > 0 ? c.raw_Bps / wmax : 0.0,
      frames_dropped, static_cast<unsigned long long>(c.skipped_live),
      static_cast<unsigned long long>(c.skipped_expired),
      static_cast<unsigned long long>(c.sum.violations), std::atof(r.outcome.load_begin.c_str()));
}

// --check: 1 (and why on stderr) unless the samples are intact, every reading client decoded
// frames in the window and knotstreamd exited cleanly.
int check_result(const run_figures& r) {
  std::string why;
  if (!integrity_ok(r.clients))
    why += " integrity (violations, mismatches, decode errors or emission-frame mismatches)";
  if (r.clients.frames_in_window_min == 0) why += " a reading client decoded no frame in the window";
  if (r.outcome.daemon_exit != 0) why += " knotstreamd exited with status " + std::to_string(r.outcome.daemon_exit);
  if (!why.empty()) {
    std::fprintf(stderr, "e2e: check failed:%s\n", why.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + p.string());
}

int report_run(const options& o, const scenario_recording& rec, const daemon_setup& daemon,
               const client_fleet& fleet, const window_marks& window,
               const std::vector<proc_sample>& samples, const run_outcome& outcome,
               const fs::path& out) {
  const client_figures clients = client_observations(fleet, window, rec.reference);
  const resource_figures resources = daemon_resources(samples, window);
  const run_figures figures{o,       rec,     daemon,  fleet.threads, fleet.workers.size(),
                            outcome, window,  clients, resources,     session_stats(fleet),
                            samples};
  const latency_histograms histograms = make_histograms(clients);
  write_outputs(figures, histograms, out);
  print_summary(figures, out);
  return o.check ? check_result(figures) : 0;
}

}  // namespace knotstream::bench
