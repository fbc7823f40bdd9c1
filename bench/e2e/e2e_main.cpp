// e2e_bench: knotstreamd under load, end to end (docs/performance.md). Builds a recording from the
// corpus, starts knotstreamd replaying it, connects N in-process clients on loopback, and writes
// result.json, latency.svg and resources.svg into --out.
#include <sched.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <thread>
#include <utility>

#include "daemon_process.hpp"
#include "e2e_client.hpp"
#include "e2e_run.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/load.hpp"
#include "tiled_recording.hpp"

namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
using namespace knotstream;
using namespace knotstream::bench;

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

// ---- the recording -----------------------------------------------------------------------------

// The tiled recording of the scenario, written to out/recording.c3d and read back: the reference
// includes the float32 rounding of the file.
scenario_recording build_recording(const options& o, const fs::path& out) {
  const fs::path corpus = !o.corpus.empty() ? fs::path(o.corpus)
                          : std::getenv("KNOTSTREAM_CORPUS_DIR")
                              ? fs::path(std::getenv("KNOTSTREAM_CORPUS_DIR"))
                              : fs::path(KNOTSTREAM_DEFAULT_CORPUS_DIR);
  scenario_recording r;
  for (const auto& name : o.sources) {
    auto t = formats::load_recording(corpus / name);
    if (!t) throw std::runtime_error(t.err().describe());
    r.sources.push_back({fs::path(name).stem().string(), std::move(*t)});
  }
  tile_options to;
  to.markers = o.markers;
  to.rate_hz = o.rate_hz;
  to.window_s = o.window_s;
  r.tiled = make_tiled_recording(r.sources, to);
  if (r.tiled.recording.frames == 0) throw std::runtime_error("a source is shorter than --window");
  r.path = out / "recording.c3d";
  {
    auto bytes = formats::write_c3d(r.tiled.recording);
    if (!bytes) throw std::runtime_error("write_c3d: " + bytes.err().describe());
    write_file(r.path, std::string(bytes->begin(), bytes->end()));
  }
  auto ref_rec = formats::load_recording(r.path);
  if (!ref_rec) throw std::runtime_error(ref_rec.err().describe());
  r.reference = std::move(*ref_rec);
  for (auto v : r.reference.valid) r.valid_samples += v;
  return r;
}

// ---- the daemon --------------------------------------------------------------------------------

// knotstreamd's command line: the paced, looping replay of the recording, and the options asked.
daemon_setup daemon_arguments(const options& o, const fs::path& rec_path, const fs::path& out) {
  daemon_setup d;
  d.ncpu = std::max(1u, std::thread::hardware_concurrency());
  d.cpu = o.daemon_cpu == -2 ? (d.ncpu >= 2 ? 0 : -1) : o.daemon_cpu;
  char bound_s[32], latency_s[32];
  std::snprintf(bound_s, sizeof bound_s, "%gmm", o.error_bound_mm);
  std::snprintf(latency_s, sizeof latency_s, "%dms", o.max_latency_ms);
  d.args = {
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
    d.args.insert(d.args.end(), {"--batch-interval", std::to_string(o.batch_interval_ms) + "ms"});
  if (o.stall_timeout_s > 0)
    d.args.insert(d.args.end(), {"--stall-timeout", std::to_string(o.stall_timeout_s) + "s"});
  if (!o.client_queue.empty()) d.args.insert(d.args.end(), {"--client-queue", o.client_queue});
  if (o.retention_s > 0)
    d.args.insert(d.args.end(), {"--retention", std::to_string(o.retention_s) + "s"});
  return d;
}

// The benchmark's own threads (the clients) keep off the daemon's core.
void keep_off_daemon_cpu(const daemon_setup& d) {
  if (d.cpu < 0 || d.ncpu < 2) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  for (unsigned c = 0; c < d.ncpu; ++c) {
    if (int(c) != d.cpu) CPU_SET(c, &set);
  }
  (void)::sched_setaffinity(0, sizeof set, &set);
}

// The daemon's CPU time and memory, sampled over the run (seconds from `origin`).
class daemon_monitor {
 public:
  daemon_monitor(pid_t pid, std::int64_t origin) : pid_(pid), origin_(origin) {}
  std::optional<proc_sample> sample() {
    if (auto s = read_proc(pid_)) {
      s->t_s = double(now_ns() - origin_) / 1e9;
      samples_.push_back(*s);
      return s;
    }
    return std::nullopt;
  }
  [[nodiscard]] const std::vector<proc_sample>& samples() const { return samples_; }

 private:
  pid_t pid_;
  std::int64_t origin_;
  std::vector<proc_sample> samples_;
};

// Lines of knotstreamd's log that report a client disconnected by the stall timeout.
std::uint64_t count_stall_disconnects(const fs::path& log_path) {
  std::uint64_t n = 0;
  std::ifstream log(log_path);
  std::string line;
  while (std::getline(log, line)) n += line.find("(stall timeout)") != std::string::npos ? 1 : 0;
  return n;
}

// ---- the clients -------------------------------------------------------------------------------

void make_clients(client_fleet& f, const options& o, std::uint16_t port, const reference& ref) {
  f.threads =
      std::clamp<std::size_t>(o.client_threads, 1, std::max<std::size_t>(1, o.clients - o.stalled));
  for (std::size_t i = 0; i < f.threads + o.stalled; ++i)
    f.ios.push_back(std::make_unique<asio::io_context>(1));
  for (std::size_t i = 0; i < std::max<std::size_t>(1, o.decode_threads); ++i)
    f.workers.push_back(std::make_unique<decode_worker>());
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
        stalled ? *f.ios[f.threads + (i - (o.clients - o.stalled))] : *f.ios[i % f.threads];
    f.clients.push_back(std::make_unique<e2e_client>(io, *f.workers[i % f.workers.size()], co, ref));
    f.is_stalled.push_back(stalled);
    f.is_recorder.push_back(recorder);
  }
}

void start_clients(client_fleet& f) {
  for (auto& io : f.ios) {
    f.guards.push_back(asio::make_work_guard(*io));
    f.io_threads.emplace_back([&io] { io->run(); });
  }
  for (auto& c : f.clients) c->start();
}

// Poll `pred` every 10 ms for at most limit_s seconds; returns its last value.
template <class Pred>
bool wait_until(Pred pred, double limit_s) {
  const std::int64_t deadline = now_ns() + std::int64_t(limit_s * 1e9);
  while (!pred() && now_ns() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return pred();
}

// True when every reading (not stalled) client satisfies `pred`.
template <class Pred>
bool every_reading_client(const client_fleet& f, Pred pred) {
  for (std::size_t i = 0; i < f.clients.size(); ++i) {
    if (!f.is_stalled[i] && !pred(*f.clients[i])) return false;
  }
  return true;
}

void stop_clients(client_fleet& f) {
  for (auto& c : f.clients) c->stop();
  f.guards.clear();
  for (auto& io : f.ios) io->stop();
  for (auto& t : f.io_threads) t.join();
  for (auto& w : f.workers) w->drain();
}

// ---- the measurement window --------------------------------------------------------------------

// Warm-up, then the window: stalled clients stop reading stall_after_s into it; the daemon is
// sampled throughout.
window_marks run_window(const options& o, client_fleet& f, daemon_monitor& mon) {
  window_marks w;
  w.w0 = now_ns() + std::int64_t(o.warmup_s * 1e9);
  w.w1 = w.w0 + std::int64_t(o.duration_s * 1e9);
  const std::int64_t stall_at = w.w0 + std::int64_t(o.stall_after_s * 1e9);
  w.bytes0.resize(f.clients.size());
  w.bytes1.resize(f.clients.size());
  bool stalled_yet = o.stalled == 0;
  while (now_ns() < w.w0) {
    mon.sample();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (std::size_t i = 0; i < f.clients.size(); ++i) w.bytes0[i] = f.clients[i]->bytes_in();
  w.p0 = mon.sample();
  w.self0 = read_proc(::getpid());
  while (now_ns() < w.w1) {
    if (!stalled_yet && now_ns() >= stall_at) {
      for (std::size_t i = 0; i < f.clients.size(); ++i) {
        if (f.is_stalled[i]) f.clients[i]->stall();
      }
      stalled_yet = true;
    }
    std::this_thread::sleep_for(
        std::chrono::milliseconds(std::clamp<std::int64_t>((w.w1 - now_ns()) / 1'000'000, 0, 250)));
    mon.sample();
  }
  for (std::size_t i = 0; i < f.clients.size(); ++i) w.bytes1[i] = f.clients[i]->bytes_in();
  w.p1 = mon.sample();
  w.self1 = read_proc(::getpid());
  w.w1_actual = now_ns();
  return w;
}

// Every reading client asks for STATS (and gets its reply, within 5 s); then the batches of the
// frames inside the window arrive: one hold (latency + a batch) and a margin.
void collect_stats_and_drain(const options& o, client_fleet& f, daemon_monitor& mon) {
  std::vector<std::uint64_t> replies0(f.clients.size());
  for (std::size_t i = 0; i < f.clients.size(); ++i) {
    replies0[i] = f.clients[i]->stats_replies();
    if (!f.is_stalled[i]) f.clients[i]->request_stats();
  }
  wait_until(
      [&] {
        for (std::size_t i = 0; i < f.clients.size(); ++i) {
          if (!f.is_stalled[i] && f.clients[i]->stats_replies() == replies0[i]) return false;
        }
        return true;
      },
      5);
  const double hold_s = 2.0 * o.max_latency_ms / 1000.0 + 0.5;
  const std::int64_t drain_end = now_ns() + std::int64_t(hold_s * 1e9);
  while (now_ns() < drain_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    mon.sample();
  }
}

int run(const options& o_in) {
  options o = o_in;
  apply_scenario(o);
  if (o.out.empty()) o.out = (fs::temp_directory_path() / "knotstream-e2e" / o.scenario).string();
  const fs::path out = o.out;
  fs::create_directories(out);
  const std::string load_begin = read_text("/proc/loadavg");
  const scenario_recording rec = build_recording(o, out);

  const daemon_setup setup = daemon_arguments(o, rec.path, out);
  std::error_code ec;
  fs::remove(out / "knotstreamd.log", ec);
  const std::int64_t origin = now_ns();
  daemon_process daemon(o.knotstreamd, setup.args, setup.cpu);
  const std::uint16_t port = daemon.wait_ready(std::chrono::seconds(20));
  keep_off_daemon_cpu(setup);
  daemon_monitor monitor(daemon.pid(), origin);
  monitor.sample();

  client_fleet fleet;
  const reference ref{&rec.reference, 0, o.error_bound_mm};  // first_counter: from the DESCRIPTOR
  make_clients(fleet, o, port, ref);
  start_clients(fleet);
  const auto all_streaming = [&] {
    return std::all_of(fleet.clients.begin(), fleet.clients.end(),
                       [](const auto& c) { return c->streaming(); });
  };
  if (!wait_until(all_streaming, 20))
    std::fprintf(stderr, "e2e: warning: not every client received KNOTS within 20 s\n");

  const window_marks window = run_window(o, fleet, monitor);
  collect_stats_and_drain(o, fleet, monitor);
  const int daemon_exit = daemon.terminate(std::chrono::seconds(15));
  for (auto& c : fleet.clients) c->release();
  wait_until([&] { return every_reading_client(fleet, [](const e2e_client& c) { return c.ended(); }); }, 5);
  stop_clients(fleet);

  run_outcome outcome;
  outcome.load_begin = load_begin;
  outcome.load_end = read_text("/proc/loadavg");
  outcome.daemon_exit = daemon_exit;
  outcome.stall_disconnects = count_stall_disconnects(out / "knotstreamd.log");
  return report_run(o, rec, setup, fleet, window, monitor.samples(), outcome, out);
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
