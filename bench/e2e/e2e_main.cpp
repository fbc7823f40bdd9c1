// e2e_bench: knotstreamd under load, end to end (docs/performance.md). Builds a recording from the
// corpus, starts knotstreamd replaying it, connects N in-process clients on loopback, and writes
// result.json, latency.svg and resources.svg into --out.
#include <sched.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "daemon_process.hpp"
#include "e2e_client.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/load.hpp"
#include "report.hpp"
#include "tiled_recording.hpp"

namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
using namespace knotstream;
using namespace knotstream::bench;
using json = nlohmann::json;

struct options {
  std::string scenario = "gait";
  double rate_hz = 0;
  std::size_t markers = 0;
  std::size_t clients = 0;
  std::size_t stalled = 0;
  double duration_s = 20;
  double warmup_s = 2;
  double stall_after_s = 2;
  double error_bound_mm = 5;
  int max_latency_ms = 100;
  int batch_interval_ms = 0;  // 0: the daemon's default
  int stall_timeout_s = 0;  // 0: the daemon's default
  int retention_s = 0;      // 0: the daemon's default
  std::string
      client_queue;  // "": the daemon's default (stalled: 16KiB, so that a stall bites sooner)
  std::size_t client_threads = 2;
  std::size_t decode_threads = 2;
  int daemon_cpu = -2;  // -2: auto (CPU 0 when there are two or more), -1: no pinning
  double window_s = 2.0;
  std::string knotstreamd = KNOTSTREAMD_DEFAULT_PATH;
  std::string corpus;
  std::vector<std::string> sources = default_tile_sources();
  std::string out;
  std::vector<std::string> labels;  // key=value, copied into the result (commit, machine notes)
  bool check = false;
};

void apply_scenario(options& o) {
  struct preset {
    double rate;
    std::size_t markers, clients, stalled;
  };
  static const std::map<std::string, preset> presets = {
      {"gait", {120, 50, 4, 0}}, {"stress", {1000, 200, 32, 0}}, {"stalled", {1000, 200, 5, 1}}};
  const auto it = presets.find(o.scenario);
  if (it == presets.end())
    throw std::runtime_error("unknown scenario '" + o.scenario + "' (gait, stress, stalled)");
  if (o.rate_hz == 0) o.rate_hz = it->second.rate;
  if (o.markers == 0) o.markers = it->second.markers;
  if (o.clients == 0) o.clients = it->second.clients;
  if (o.stalled == 0) o.stalled = it->second.stalled;
  if (o.scenario == "stalled") {
    // A stalled reader is noticed once the socket buffers between it and the daemon are full and
    // a write has waited the stall timeout. At ~12 kB/s that takes minutes with the defaults.
    if (o.client_queue.empty()) o.client_queue = "16KiB";
    if (o.stall_timeout_s == 0) o.stall_timeout_s = 5;
  }
  if (o.stalled >= o.clients)
    throw std::runtime_error("--stalled must leave at least one client reading");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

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

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + p.string());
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

int run(const options& o_in) {
  options o = o_in;
  apply_scenario(o);
  if (o.out.empty()) o.out = (fs::temp_directory_path() / "knotstream-e2e" / o.scenario).string();
  const fs::path out = o.out;
  fs::create_directories(out);
  const std::string load_begin = read_text("/proc/loadavg");

  // ---- the recording ---------------------------------------------------------------------------
  const fs::path corpus = !o.corpus.empty() ? fs::path(o.corpus)
                          : std::getenv("KNOTSTREAM_CORPUS_DIR")
                              ? fs::path(std::getenv("KNOTSTREAM_CORPUS_DIR"))
                              : fs::path(KNOTSTREAM_DEFAULT_CORPUS_DIR);
  std::vector<tile_source> sources;
  for (const auto& name : o.sources) {
    auto t = formats::load_recording(corpus / name);
    if (!t) throw std::runtime_error(t.err().describe());
    sources.push_back({fs::path(name).stem().string(), std::move(*t)});
  }
  tile_options to;
  to.markers = o.markers;
  to.rate_hz = o.rate_hz;
  to.window_s = o.window_s;
  auto tiled = make_tiled_recording(sources, to);
  if (tiled.recording.frames == 0) throw std::runtime_error("a source is shorter than --window");
  const fs::path rec_path = out / "recording.c3d";
  {
    auto bytes = formats::write_c3d(tiled.recording);
    if (!bytes) throw std::runtime_error("write_c3d: " + bytes.err().describe());
    write_file(rec_path, std::string(bytes->begin(), bytes->end()));
  }
  // The reference is the file read back the way the daemon reads it (float32 rounding included).
  auto ref_rec = formats::load_recording(rec_path);
  if (!ref_rec) throw std::runtime_error(ref_rec.err().describe());
  const trajectory& ref_t = *ref_rec;
  std::uint64_t valid_samples = 0;
  for (auto v : ref_t.valid) valid_samples += v;

  // ---- the daemon ------------------------------------------------------------------------------
  const unsigned ncpu = std::max(1u, std::thread::hardware_concurrency());
  const int daemon_cpu = o.daemon_cpu == -2 ? (ncpu >= 2 ? 0 : -1) : o.daemon_cpu;
  char bound_s[32], latency_s[32];
  std::snprintf(bound_s, sizeof bound_s, "%gmm", o.error_bound_mm);
  std::snprintf(latency_s, sizeof latency_s, "%dms", o.max_latency_ms);
  std::vector<std::string> dargs = {
      "--replay",      rec_path.string(),
      "--paced",       "true",
      "--loop",        "true",
      "--port",        "0",
      "--error-bound", bound_s,
      "--max-latency", latency_s,
      "--max-clients", std::to_string(std::max<std::size_t>(64, o.clients + 4)),
      "--log-file",    (out / "knotstreamd.log").string(),
      "--log-level",   "info"};
  if (o.batch_interval_ms > 0)
    dargs.insert(dargs.end(), {"--batch-interval", std::to_string(o.batch_interval_ms) + "ms"});
  if (o.stall_timeout_s > 0)
    dargs.insert(dargs.end(), {"--stall-timeout", std::to_string(o.stall_timeout_s) + "s"});
  if (!o.client_queue.empty()) dargs.insert(dargs.end(), {"--client-queue", o.client_queue});
  if (o.retention_s > 0)
    dargs.insert(dargs.end(), {"--retention", std::to_string(o.retention_s) + "s"});
  std::error_code ec;
  fs::remove(out / "knotstreamd.log", ec);
  const std::int64_t origin = now_ns();
  daemon_process daemon(o.knotstreamd, dargs, daemon_cpu);
  const std::uint16_t port = daemon.wait_ready(std::chrono::seconds(20));
  if (daemon_cpu >= 0 && ncpu >= 2) {
    // The benchmark's own threads (the clients) keep off the daemon's core.
    cpu_set_t set;
    CPU_ZERO(&set);
    for (unsigned c = 0; c < ncpu; ++c) {
      if (int(c) != daemon_cpu) CPU_SET(c, &set);
    }
    (void)::sched_setaffinity(0, sizeof set, &set);
  }
  std::vector<proc_sample> samples;
  const auto sample_daemon = [&] {
    if (auto s = read_proc(daemon.pid())) {
      s->t_s = double(now_ns() - origin) / 1e9;
      samples.push_back(*s);
      return s;
    }
    return std::optional<proc_sample>{};
  };
  sample_daemon();

  // ---- the clients -----------------------------------------------------------------------------
  const std::size_t threads =
      std::clamp<std::size_t>(o.client_threads, 1, std::max<std::size_t>(1, o.clients - o.stalled));
  std::vector<std::unique_ptr<asio::io_context>> ios;
  for (std::size_t i = 0; i < threads + o.stalled; ++i)
    ios.push_back(std::make_unique<asio::io_context>(1));
  std::vector<std::unique_ptr<decode_worker>> workers;
  for (std::size_t i = 0; i < std::max<std::size_t>(1, o.decode_threads); ++i)
    workers.push_back(std::make_unique<decode_worker>());
  std::vector<std::unique_ptr<e2e_client>> clients;
  std::vector<bool> is_stalled, is_recorder;
  const reference ref{&ref_t, 0, o.error_bound_mm};  // first_counter: from the DESCRIPTOR
  for (std::size_t i = 0; i < o.clients; ++i) {
    const bool stalled = i >= o.clients - o.stalled;
    const bool recorder = stalled || i % 2 == 0;  // alternate recorders (record) and viewers (live)
    client::client_options co;
    co.port = port;
    co.client_name = (stalled    ? "e2e-stalled-"
                      : recorder ? "e2e-recorder-"
                                 : "e2e-viewer-") +
                     std::to_string(i);
    co.client_role = recorder ? protocol::role::recorder : protocol::role::viewer;
    co.delivery_class = recorder ? protocol::delivery::record : protocol::delivery::live;
    asio::io_context& io =
        stalled ? *ios[threads + (i - (o.clients - o.stalled))] : *ios[i % threads];
    clients.push_back(std::make_unique<e2e_client>(io, *workers[i % workers.size()], co, ref));
    is_stalled.push_back(stalled);
    is_recorder.push_back(recorder);
  }
  std::vector<asio::executor_work_guard<asio::io_context::executor_type>> guards;
  std::vector<std::thread> io_threads;
  for (auto& io : ios) {
    guards.push_back(asio::make_work_guard(*io));
    io_threads.emplace_back([&io] { io->run(); });
  }
  for (auto& c : clients) c->start();
  const auto wait_until = [&](auto pred, double limit_s) {
    const std::int64_t deadline = now_ns() + std::int64_t(limit_s * 1e9);
    while (!pred() && now_ns() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return pred();
  };
  const bool all_streaming = wait_until(
      [&] {
        return std::all_of(clients.begin(), clients.end(),
                           [](const auto& c) { return c->streaming(); });
      },
      20);
  if (!all_streaming)
    std::fprintf(stderr, "e2e: warning: not every client received KNOTS within 20 s\n");

  // ---- the measurement window
  // --------------------------------------------------------------------
  const std::int64_t w0 = now_ns() + std::int64_t(o.warmup_s * 1e9);
  const std::int64_t w1 = w0 + std::int64_t(o.duration_s * 1e9);
  const std::int64_t stall_at = w0 + std::int64_t(o.stall_after_s * 1e9);
  std::vector<std::uint64_t> bytes0(clients.size()), bytes1(clients.size());
  std::optional<proc_sample> p0, p1;
  bool stalled_yet = o.stalled == 0;
  while (now_ns() < w0) {
    sample_daemon();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (std::size_t i = 0; i < clients.size(); ++i) bytes0[i] = clients[i]->bytes_in();
  p0 = sample_daemon();
  const auto self0 = read_proc(::getpid());
  while (now_ns() < w1) {
    if (!stalled_yet && now_ns() >= stall_at) {
      for (std::size_t i = 0; i < clients.size(); ++i) {
        if (is_stalled[i]) clients[i]->stall();
      }
      stalled_yet = true;
    }
    std::this_thread::sleep_for(
        std::chrono::milliseconds(std::clamp<std::int64_t>((w1 - now_ns()) / 1'000'000, 0, 250)));
    sample_daemon();
  }
  for (std::size_t i = 0; i < clients.size(); ++i) bytes1[i] = clients[i]->bytes_in();
  p1 = sample_daemon();
  const auto self1 = read_proc(::getpid());
  const std::int64_t w1_actual = now_ns();
  std::vector<std::uint64_t> replies0(clients.size());
  for (std::size_t i = 0; i < clients.size(); ++i) {
    replies0[i] = clients[i]->stats_replies();
    if (!is_stalled[i]) clients[i]->request_stats();
  }
  wait_until(
      [&] {
        for (std::size_t i = 0; i < clients.size(); ++i) {
          if (!is_stalled[i] && clients[i]->stats_replies() == replies0[i]) return false;
        }
        return true;
      },
      5);
  // Let the batches of frames inside the window arrive: one hold (latency + a batch) and a margin.
  const double hold_s = 2.0 * o.max_latency_ms / 1000.0 + 0.5;
  const std::int64_t drain_end = now_ns() + std::int64_t(hold_s * 1e9);
  while (now_ns() < drain_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    sample_daemon();
  }
  const int daemon_exit = daemon.terminate(std::chrono::seconds(15));
  for (auto& c : clients) c->release();
  wait_until(
      [&] {
        for (std::size_t i = 0; i < clients.size(); ++i) {
          if (!is_stalled[i] && !clients[i]->ended()) return false;
        }
        return true;
      },
      5);
  for (auto& c : clients) c->stop();
  guards.clear();
  for (auto& io : ios) io->stop();
  for (auto& t : io_threads) t.join();
  for (auto& w : workers) w->drain();
  const std::string load_end = read_text("/proc/loadavg");
  std::uint64_t stall_disconnects = 0;
  {
    std::ifstream log(out / "knotstreamd.log");
    std::string line;
    while (std::getline(log, line))
      stall_disconnects += line.find("(stall timeout)") != std::string::npos ? 1 : 0;
  }

  // ---- figures
  // -----------------------------------------------------------------------------------
  const e2e_client* any = nullptr;
  for (std::size_t i = 0; i < clients.size(); ++i) {
    if (!is_stalled[i] && clients[i]->rate_hz() > 0) any = clients[i].get();
  }
  if (any == nullptr) throw std::runtime_error("no client received a DESCRIPTOR");
  const double rate = any->rate_hz();
  const std::uint64_t base = any->first_frame();
  // The replay's t0: every TIME stamp is the schedule plus the replay thread's wake-up lateness
  // (>= 0), so the smallest (stamp - offset) is the closest estimate of the schedule's origin.
  std::map<std::uint64_t, std::int64_t> time_stamps;
  for (const auto& c : clients) {
    for (const auto& t : c->times()) time_stamps[t.frame] = t.host_ns;
  }
  if (time_stamps.empty()) throw std::runtime_error("no TIME record was received");
  std::int64_t t0 = INT64_MAX;
  for (const auto& [f, ns] : time_stamps)
    t0 = std::min(t0, ns - schedule_offset_ns(f - base, rate));
  const auto sched = [&](std::uint64_t f) { return t0 + schedule_offset_ns(f - base, rate); };
  std::vector<double> lateness_us;
  for (const auto& [f, ns] : time_stamps) {
    if (ns >= w0 && ns <= w1_actual) lateness_us.push_back(double(ns - sched(f)) / 1e3);
  }

  std::vector<double> hold_us, total_us, proc_us, recv_us, decode_us, service_us;
  check_totals sum;
  std::uint64_t convention = 0, decode_errors = 0, skipped_live = 0, skipped_expired = 0,
                skipped_late = 0;
  json per_client = json::array();
  std::vector<double> wire_Bps;
  const double window_s = double(w1_actual - w0) / 1e9;
  const double raw_Bps = rate * double(ref_t.marker_count()) * 12.0;
  std::uint64_t frames_in_window_min = UINT64_MAX;
  for (std::size_t i = 0; i < clients.size(); ++i) {
    const auto& c = *clients[i];
    std::uint64_t frames_in_window = 0;
    std::vector<double> cproc;
    if (!is_stalled[i]) {
      for (const auto& b : c.batches()) {
        const std::int64_t te = sched(b.emitted_at);
        if (b.count == 0 || b.final_flush || te < w0 || te > w1_actual) continue;
        proc_us.push_back(double(b.decoded_ns - te) / 1e3);
        cproc.push_back(proc_us.back());
        recv_us.push_back(double(b.received_ns - te) / 1e3);
        decode_us.push_back(double(b.decoded_ns - b.received_ns) / 1e3);
        service_us.push_back(double(b.decoded_ns - b.started_ns) / 1e3);
        for (std::uint64_t f = b.first; f < b.first + b.count; ++f) {
          hold_us.push_back(double(te - sched(f)) / 1e3);
          total_us.push_back(double(b.decoded_ns - sched(f)) / 1e3);
        }
        frames_in_window += b.count;
      }
      frames_in_window_min = std::min(frames_in_window_min, frames_in_window);
      wire_Bps.push_back(double(bytes1[i] - bytes0[i]) / window_s);
    }
    const auto& k = c.check();
    sum.frames += k.frames;
    sum.samples += k.samples;
    sum.violations += k.violations;
    sum.validity_mismatches += k.validity_mismatches;
    sum.frames_out_of_order += k.frames_out_of_order;
    sum.max_error_mm = std::max(sum.max_error_mm, k.max_error_mm);
    convention += c.convention_mismatches();
    decode_errors += c.decode_errors();
    skipped_live += c.skipped_records(protocol::skip_reason::live_policy);
    skipped_expired += c.skipped_records(protocol::skip_reason::expired);
    skipped_late += c.skipped_records(protocol::skip_reason::late_join);
    json st = json::object();
    for (const auto& [n, v] : c.last_stats()) st[n] = v;
    const auto d = summarize(cproc);
    per_client.push_back(
        {{"name", c.name()},
         {"delivery", is_recorder[i] ? "record" : "live"},
         {"stalled", bool(is_stalled[i])},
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
         {"wire_bytes_per_s", is_stalled[i] ? 0.0 : double(bytes1[i] - bytes0[i]) / window_s},
         {"processing_transport_ms_p99", d.p99 / 1e3},
         {"processing_transport_ms_max", d.max / 1e3},
         {"stats", st}});
  }
  if (frames_in_window_min == UINT64_MAX) frames_in_window_min = 0;

  // Daemon CPU and memory over the window.
  const double cpu_pct =
      p0 && p1 ? 100.0 * ((p1->cpu_user_s + p1->cpu_sys_s) - (p0->cpu_user_s + p0->cpu_sys_s)) /
                     (p1->t_s - p0->t_s)
               : 0.0;
  std::vector<std::pair<double, double>> rss_pts;
  std::uint64_t rss_max = 0;
  for (const auto& s : samples) {
    if (p0 && p1 && s.t_s >= p0->t_s && s.t_s <= p1->t_s) {
      rss_pts.emplace_back(s.t_s, double(s.rss_kib));
      rss_max = std::max(rss_max, s.rss_kib);
    }
  }
  json sample_rows = json::array();
  for (const auto& s : samples)
    sample_rows.push_back({s.t_s, s.cpu_user_s, s.cpu_sys_s, s.rss_kib, s.threads});

  // STATS of the first client that answered (the session counters are the same for every client).
  json stats = json::object();
  for (std::size_t i = 0; i < clients.size(); ++i) {
    if (is_stalled[i] || clients[i]->last_stats().empty()) continue;
    for (const auto& [n, v] : clients[i]->last_stats()) {
      if (n.rfind("client.", 0) != 0) stats[n] = v;
    }
    break;
  }
  const double frames_dropped = stats.value("frames_dropped", 0.0);
  std::sort(wire_Bps.begin(), wire_Bps.end());
  const double wire_median = wire_Bps.empty() ? 0 : wire_Bps[wire_Bps.size() / 2];
  const double wire_max = wire_Bps.empty() ? 0 : wire_Bps.back();

  const auto to_ms = [](distribution d) {
    d.p50 /= 1e3, d.p99 /= 1e3, d.p999 /= 1e3, d.max /= 1e3, d.mean /= 1e3;
    return to_json(d);
  };
  const auto dproc = summarize(proc_us);
  const auto h_hold = make_log_histogram(hold_us, 10, 1e7, 10);
  const auto h_proc = make_log_histogram(proc_us, 10, 1e7, 10);
  const auto h_total = make_log_histogram(total_us, 10, 1e7, 10);

  json labels = json::object();
  for (const auto& l : o.labels) {
    const auto eq = l.find('=');
    if (eq == std::string::npos)
      labels[l] = true;
    else
      labels[l.substr(0, eq)] = l.substr(eq + 1);
  }
  json sources_j = json::array();
  for (std::size_t s = 0; s < sources.size(); ++s) {
    std::size_t used = 0;
    for (const auto& ch : tiled.channels) used += ch.source == s ? 1 : 0;
    sources_j.push_back({{"file", o.sources[s]},
                         {"rate_hz", sources[s].recording.rate_hz},
                         {"markers", sources[s].recording.marker_count()},
                         {"channels_used", used}});
  }
  const bool integrity_ok =
      sum.violations == 0 && sum.validity_mismatches == 0 && decode_errors == 0 && convention == 0;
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
                   {"client_threads", threads},
                   {"decode_threads", workers.size()},
                   {"daemon_cpu", daemon_cpu},
                   {"source", "knotstreamd replay source (paced, looping) of recording.c3d"},
                   {"daemon_args", dargs}}},
                 {"machine",
                  {{"cpu_model", cpu_model()},
                   {"nproc", ncpu},
                   {"loadavg_begin", load_begin},
                   {"loadavg_end", load_end}}},
                 {"labels", labels},
                 {"recording",
                  {{"markers", ref_t.marker_count()},
                   {"rate_hz", ref_t.rate_hz},
                   {"frames", ref_t.frames},
                   {"period_s", double(ref_t.frames) / ref_t.rate_hz},
                   {"valid_samples", valid_samples},
                   {"window_s", o.window_s},
                   {"sources", sources_j}}},
                 {"window_s", window_s},
                 {"latency_ms",
                  {{"algorithmic_hold", to_ms(summarize(hold_us))},
                   {"processing_transport", to_ms(dproc)},
                   {"processing_transport_receive", to_ms(summarize(recv_us))},
                   {"processing_transport_decode", to_ms(summarize(decode_us))},
                   {"client_decode_service", to_ms(summarize(service_us))},
                   {"total", to_ms(summarize(total_us))},
                   {"source_lateness", to_ms(summarize(lateness_us))},
                   {"codec_max_latency_frames", any->latency_frames()},
                   {"codec_batch_frames", any->batch_frames()}}},
                 {"histograms_us",
                  {{"algorithmic_hold", to_json(h_hold)},
                   {"processing_transport", to_json(h_proc)},
                   {"total", to_json(h_total)}}},
                 {"daemon",
                  {{"cpu_percent_of_one_core", cpu_pct},
                   {"rss_kib_begin", p0 ? p0->rss_kib : 0},
                   {"rss_kib_end", p1 ? p1->rss_kib : 0},
                   {"rss_kib_max", rss_max},
                   {"rss_slope_kib_per_s", slope(rss_pts)},
                   {"exit_status", daemon_exit},
                   {"clients_disconnected_by_stall_timeout", stall_disconnects},
                   {"benchmark_process_cpu_percent_of_one_core",
                    self0 && self1 && p1 && p0 ? 100.0 *
                                                     (self1->cpu_user_s + self1->cpu_sys_s -
                                                      self0->cpu_user_s - self0->cpu_sys_s) /
                                                     (p1->t_s - p0->t_s)
                                               : 0.0},
                   {"samples_columns", {"t_s", "cpu_user_s", "cpu_sys_s", "rss_kib", "threads"}},
                   {"samples", sample_rows}}},
                 {"wire",
                  {{"raw_float32_bytes_per_s", raw_Bps},
                   {"per_client_bytes_per_s_median", wire_median},
                   {"per_client_bytes_per_s_max", wire_max},
                   {"live_ratio_median", wire_median > 0 ? raw_Bps / wire_median : 0.0},
                   {"live_ratio_worst", wire_max > 0 ? raw_Bps / wire_max : 0.0}}},
                 {"integrity",
                  {{"frames_decoded", sum.frames},
                   {"samples_checked", sum.samples},
                   {"violations", sum.violations},
                   {"validity_mismatches", sum.validity_mismatches},
                   {"frames_out_of_order", sum.frames_out_of_order},
                   {"max_error_mm", sum.max_error_mm},
                   {"decode_errors", decode_errors},
                   {"emission_frame_mismatches", convention},
                   {"frames_dropped", frames_dropped},
                   {"records_skipped",
                    {{"live_policy", skipped_live},
                     {"expired", skipped_expired},
                     {"late_join", skipped_late}}},
                   {"min_frames_in_window_per_reading_client", frames_in_window_min}}},
                 {"stats", stats},
                 {"clients", per_client}};
  result["goals"] = {{"zero_frames_dropped", frames_dropped == 0},
                     {"zero_violations", sum.violations == 0 && sum.validity_mismatches == 0},
                     {"processing_transport_p99_below_1ms", dproc.p99 < 1000.0},
                     {"daemon_cpu_below_25_percent", cpu_pct < 25.0},
                     {"wire_25x_below_raw", wire_max > 0 && raw_Bps / wire_max >= 25.0}};
  write_file(out / "result.json", result.dump(2) + "\n");
  char title[256];
  std::snprintf(title, sizeof title, "%s: %g Hz x %zu markers x %zu clients, latency per frame",
                o.scenario.c_str(), o.rate_hz, o.markers, o.clients);
  write_file(out / "latency.svg",
             histogram_svg(title, "latency",
                           {{"algorithmic hold", &h_hold},
                            {"processing + transport (per batch)", &h_proc},
                            {"total", &h_total}},
                           {{1000.0, "1 ms"}, {o.max_latency_ms * 1000.0, "max_latency"}}));
  std::snprintf(title, sizeof title, "%s: knotstreamd memory and CPU", o.scenario.c_str());
  write_file(out / "resources.svg",
             resources_svg(title, samples, p0 ? p0->t_s : 0, p1 ? p1->t_s : 0));

  std::printf("%s: %g Hz x %zu markers x %zu clients (%zu stalled), %.1f s window; load %s -> %s\n",
              o.scenario.c_str(), o.rate_hz, o.markers, o.clients, o.stalled, window_s,
              load_begin.c_str(), load_end.c_str());
  std::printf("  hold ms          p50 %.3f p99 %.3f p99.9 %.3f max %.3f\n",
              summarize(hold_us).p50 / 1e3, summarize(hold_us).p99 / 1e3,
              summarize(hold_us).p999 / 1e3, summarize(hold_us).max / 1e3);
  std::printf("  proc+transport ms p50 %.3f p99 %.3f p99.9 %.3f max %.3f (%llu batches)\n",
              dproc.p50 / 1e3, dproc.p99 / 1e3, dproc.p999 / 1e3, dproc.max / 1e3,
              static_cast<unsigned long long>(dproc.count));
  std::printf(
      "    of which to the client's receipt p50 %.3f p99 %.3f; decode queue+service p50 %.3f p99 "
      "%.3f; service alone p50 %.3f p99 %.3f\n",
      summarize(recv_us).p50 / 1e3, summarize(recv_us).p99 / 1e3, summarize(decode_us).p50 / 1e3,
      summarize(decode_us).p99 / 1e3, summarize(service_us).p50 / 1e3,
      summarize(service_us).p99 / 1e3);
  std::printf("  source lateness ms p50 %.3f max %.3f (%zu TIME stamps)\n",
              summarize(lateness_us).p50 / 1e3, summarize(lateness_us).max / 1e3,
              lateness_us.size());
  std::printf(
      "  daemon's STATS (whole session): processing (arrival -> logged) us p50 %.0f p99 %.0f max %.0f; "
      "delivery (logged -> written) us p50 %.0f p99 %.0f max %.0f\n",
      stats.value("processing_us_p50", 0.0), stats.value("processing_us_p99", 0.0),
      stats.value("processing_us_max", 0.0), stats.value("delivery_us_p50", 0.0),
      stats.value("delivery_us_p99", 0.0), stats.value("delivery_us_max", 0.0));
  std::printf("  daemon CPU %.1f%% of a core, RSS %llu -> %llu KiB (slope %.1f KiB/s)\n", cpu_pct,
              static_cast<unsigned long long>(p0 ? p0->rss_kib : 0),
              static_cast<unsigned long long>(p1 ? p1->rss_kib : 0), slope(rss_pts));
  std::printf("  wire per client %.0f B/s (max %.0f) vs raw %.0f B/s: ratio %.1f (worst %.1f)\n",
              wire_median, wire_max, raw_Bps, wire_median > 0 ? raw_Bps / wire_median : 0.0,
              wire_max > 0 ? raw_Bps / wire_max : 0.0);
  std::printf(
      "  frames dropped %.0f, skipped live %llu expired %llu; %llu frames / %llu samples checked: "
      "%llu violations, "
      "%llu validity mismatches, max error %.3f mm (bound %g)\n",
      frames_dropped, static_cast<unsigned long long>(skipped_live),
      static_cast<unsigned long long>(skipped_expired), static_cast<unsigned long long>(sum.frames),
      static_cast<unsigned long long>(sum.samples), static_cast<unsigned long long>(sum.violations),
      static_cast<unsigned long long>(sum.validity_mismatches), sum.max_error_mm, o.error_bound_mm);
  if (o.stalled > 0) {
    std::printf("  stalled clients: %zu; disconnected by the daemon's stall timeout: %llu\n",
                o.stalled, static_cast<unsigned long long>(stall_disconnects));
  }
  std::printf("  wrote %s\n", (out / "result.json").c_str());
  // The Markdown row run_e2e.sh collects (docs/performance.md's table).
  const auto dh = summarize(hold_us);
  const auto drecv = summarize(recv_us);
  const double bench_cpu =
      result["daemon"]["benchmark_process_cpu_percent_of_one_core"].get<double>();
  std::printf(
      "| %s | %g Hz × %zu × %zu%s | %.1f / %.1f | %.2f / %.2f / %.2f / %.2f | %.2f / %.2f | %.1f | "
      "%.0f | %.1f→%.1f | "
      "%.0f (%.0f×) | %.0f | %llu live, %llu expired | %llu | %.2f |\n",
      o.scenario.c_str(), o.rate_hz, o.markers, o.clients,
      o.stalled ? (" (" + std::to_string(o.stalled) + " stalled)").c_str() : "", dh.p50 / 1e3,
      dh.p99 / 1e3, dproc.p50 / 1e3, dproc.p99 / 1e3, dproc.p999 / 1e3, dproc.max / 1e3,
      drecv.p50 / 1e3, drecv.p99 / 1e3, cpu_pct, bench_cpu, double(p0 ? p0->rss_kib : 0) / 1024.0,
      double(p1 ? p1->rss_kib : 0) / 1024.0, wire_max, wire_max > 0 ? raw_Bps / wire_max : 0.0,
      frames_dropped, static_cast<unsigned long long>(skipped_live),
      static_cast<unsigned long long>(skipped_expired),
      static_cast<unsigned long long>(sum.violations), std::atof(load_begin.c_str()));

  if (o.check) {
    std::string why;
    if (!integrity_ok)
      why += " integrity (violations, mismatches, decode errors or emission-frame mismatches)";
    if (frames_in_window_min == 0) why += " a reading client decoded no frame in the window";
    if (daemon_exit != 0) why += " knotstreamd exited with status " + std::to_string(daemon_exit);
    if (!why.empty()) {
      std::fprintf(stderr, "e2e: check failed:%s\n", why.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  options o;
  CLI::App app{"e2e_bench: knotstreamd end to end under load (docs/performance.md)"};
  app.add_option("--scenario", o.scenario,
                 "gait (120 Hz x 50 x 4), stress (1000 Hz x 200 x 32), stalled (1000 Hz x 200, 4 + "
                 "1 stalled)");
  app.add_option("--rate", o.rate_hz, "frame rate, Hz (default: the scenario's)");
  app.add_option("--markers", o.markers, "markers (default: the scenario's)");
  app.add_option("--clients", o.clients,
                 "clients, stalled ones included (default: the scenario's)");
  app.add_option("--stalled", o.stalled,
                 "how many of the clients stop reading (default: the scenario's)");
  app.add_option("--duration", o.duration_s, "measurement window, seconds");
  app.add_option("--warmup", o.warmup_s, "seconds between every client streaming and the window");
  app.add_option("--stall-after", o.stall_after_s,
                 "seconds into the window at which stalled clients stop reading");
  app.add_option("--error-bound", o.error_bound_mm, "codec error bound, mm");
  app.add_option("--max-latency", o.max_latency_ms, "codec max latency, ms");
  app.add_option("--batch-interval", o.batch_interval_ms, "daemon codec.batch_interval, ms (0: its default)");
  app.add_option("--stall-timeout", o.stall_timeout_s,
                 "daemon delivery.stall_timeout, s (0: its default)");
  app.add_option(
      "--client-queue", o.client_queue,
      "daemon delivery.client_queue_bytes, e.g. 64KiB (default: its own; stalled: 16KiB)");
  app.add_option("--retention", o.retention_s, "daemon delivery.retention, s (0: its default)");
  app.add_option("--client-threads", o.client_threads,
                 "io_context threads receiving for the reading clients");
  app.add_option("--decode-threads", o.decode_threads,
                 "threads decoding and checking the clients' records");
  app.add_option("--daemon-cpu", o.daemon_cpu,
                 "pin knotstreamd to this CPU (-1: no pinning; default CPU 0 when nproc >= 2)");
  app.add_option("--window", o.window_s,
                 "seconds of each source file played forward then backward");
  app.add_option("--knotstreamd", o.knotstreamd, "path of knotstreamd");
  app.add_option("--corpus", o.corpus,
                 "corpus folder (default $KNOTSTREAM_CORPUS_DIR, else the build's)");
  app.add_option("--sources", o.sources, "corpus files to build the recording from");
  app.add_option("--out", o.out, "output folder (default $TMPDIR/knotstream-e2e/<scenario>)");
  app.add_option("--label", o.labels, "key=value copied into the result (commit, notes)");
  app.add_flag(
      "--check", o.check,
      "exit 1 unless every sample is within the bound and every reading client decoded frames");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "e2e_bench: error: %s\n", e.what());
    return 2;
  }
}
