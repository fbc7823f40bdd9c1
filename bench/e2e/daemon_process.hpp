#pragma once
/// \file
/// daemon_process: knotstreamd as a child process for the end-to-end benchmark. Started with a
/// private NOTIFY_SOCKET so that its readiness (READY=1, after the listener is bound and the
/// source is open) and its port (the STATUS= line) come from the daemon's own systemd protocol.
/// Its CPU time and resident memory are read from /proc/<pid>/stat and /proc/<pid>/status.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace knotstream::bench {

/// CPU time and memory of a process at one instant.
struct proc_sample {
  double t_s = 0;             ///< seconds since the benchmark's time origin (CLOCK_MONOTONIC)
  double cpu_user_s = 0;      ///< utime, seconds
  double cpu_sys_s = 0;       ///< stime, seconds
  std::uint64_t rss_kib = 0;  ///< VmRSS
  std::uint64_t threads = 0;  ///< Threads
};

/// Read /proc/<pid>/stat and /proc/<pid>/status; nullopt when the process is gone.
std::optional<proc_sample> read_proc(pid_t pid);

class daemon_process {
 public:
  /// Fork and exec `exe` with `args`; `cpu` >= 0 pins the child to that CPU first. Throws
  /// std::runtime_error when the notify socket cannot be made.
  daemon_process(const std::string& exe, const std::vector<std::string>& args, int cpu);
  /// SIGKILL if it is still running.
  ~daemon_process();
  daemon_process(const daemon_process&) = delete;
  daemon_process& operator=(const daemon_process&) = delete;

  /// Wait for READY=1 (at most `limit`); returns the TCP port from its STATUS line. Throws
  /// std::runtime_error when the daemon exits or does not get ready in time.
  std::uint16_t wait_ready(std::chrono::milliseconds limit);
  /// SIGTERM, then wait for the exit (at most `limit`; SIGKILL after). Returns the exit status
  /// (128 + signal when killed, -1 when it had to be killed).
  int terminate(std::chrono::milliseconds limit);
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int notify_fd_ = -1;
  std::string notify_path_;
};

}  // namespace knotstream::bench
