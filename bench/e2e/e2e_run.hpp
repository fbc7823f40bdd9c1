#pragma once
/// \file
/// e2e_run: what one e2e_bench run sets up and observes (the options, the recording, knotstreamd's
/// command line, the clients, the measurement window), shared by the run itself (e2e_main.cpp) and
/// its figures and outputs (e2e_results.cpp). Only e2e_bench includes it.

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "e2e_client.hpp"
#include "knotstream/core/trajectory.hpp"
#include "tiled_recording.hpp"

namespace knotstream::bench {

/// The command line (main's CLI11 options); a scenario fills what is left 0 or empty.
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

/// The recording knotstreamd replays and the reference its clients are checked against.
struct scenario_recording {
  std::vector<tile_source> sources;
  tiled_recording tiled;
  std::filesystem::path path;  // recording.c3d, what knotstreamd replays
  trajectory reference;        // that file read back the way the daemon reads it
  std::uint64_t valid_samples = 0;
};

/// knotstreamd's command line and CPU pinning.
struct daemon_setup {
  unsigned ncpu = 1;
  int cpu = -1;  // the CPU knotstreamd is pinned to, -1: none
  std::vector<std::string> args;
};

/// The in-process clients, their io_context threads and decode workers. The stalled clients (the
/// last o.stalled) each have an io_context of their own, so that stalling one blocks no other.
struct client_fleet {
  std::size_t threads = 0;  // io threads of the reading clients
  std::vector<std::unique_ptr<boost::asio::io_context>> ios;
  std::vector<std::unique_ptr<decode_worker>> workers;
  std::vector<std::unique_ptr<e2e_client>> clients;
  std::vector<bool> is_stalled, is_recorder;
  std::vector<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> guards;
  std::vector<std::thread> io_threads;
};

/// What the measurement window observed.
struct window_marks {
  std::int64_t w0 = 0, w1 = 0, w1_actual = 0;  // planned start and end, actual end (ns)
  std::vector<std::uint64_t> bytes0, bytes1;   // per client, at the window's start and end
  std::optional<proc_sample> p0, p1;           // the daemon at the window's start and end
  std::optional<proc_sample> self0, self1;     // this process at the window's start and end
};

/// What the run observed outside the window.
struct run_outcome {
  std::string load_begin, load_end;     // /proc/loadavg before and after
  int daemon_exit = 0;                  // knotstreamd's exit status (SIGTERM at the end)
  std::uint64_t stall_disconnects = 0;  // clients the daemon's log reports cut by the stall timeout
};

/// Write `text` to `p`; throws std::runtime_error on failure.
void write_file(const std::filesystem::path& p, const std::string& text);

/// The figures of a finished run: writes result.json, latency.svg and resources.svg into `out`,
/// prints the summary and the Markdown row run_e2e.sh collects, and returns the exit status
/// (with o.check: 1 unless every sample is intact, every reading client decoded frames in the
/// window and knotstreamd exited cleanly). Throws std::runtime_error when no client received a
/// DESCRIPTOR or a TIME record. The io threads must have stopped.
int report_run(const options& o, const scenario_recording& rec, const daemon_setup& daemon,
               const client_fleet& fleet, const window_marks& window,
               const std::vector<proc_sample>& samples, const run_outcome& outcome,
               const std::filesystem::path& out);

}  // namespace knotstream::bench
