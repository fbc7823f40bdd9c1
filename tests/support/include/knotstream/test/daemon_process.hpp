#pragma once
/// \file
/// knotstreamd as a black box, for the process-level tests (tests/faults, tests/tools): the
/// daemon in a child process, started once its READY=1 came with the address it listens on.
/// Header-only, POSIX; the test passes the daemon's path (its KNOTSTREAMD_PATH).

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "knotstream/test/process.hpp"

namespace knotstream::test {

/// knotstreamd (`exe`) in a child process with `args`: READY=1 awaited (20 s at most) on a fake
/// notify socket, which a thread then keeps draining (a full notify socket would block the
/// daemon's loop: systemd always reads it), keeping every STATUS= line (one every 100 ms:
/// WATCHDOG_USEC is set). The log goes to `log_file` when given (--log-file); `env` adds to the
/// child's environment ("NAME=value"). SIGKILLed by the destructor if still running.
class daemon_process {
 public:
  daemon_process(std::string exe, std::vector<std::string> args, const std::string& log_file = {},
                 std::vector<std::string> env = {})
      : ns_(std::make_unique<notify_socket>()) {
    if (!log_file.empty()) args.insert(args.end(), {"--log-file", log_file});
    env.push_back(ns_->env());
    env.push_back("WATCHDOG_USEC=200000");  // STATUS= every 100 ms
    proc_ = std::make_unique<child_process>(std::move(exe), std::move(args), std::move(env));
    // A loaded machine may take a while to start it; READY=1 carries the bound address.
    if (auto ready = ns_->wait_for("READY=1", std::chrono::seconds(20))) {
      endpoint = listen_endpoint(*ready);
      if (!endpoint.empty()) port = static_cast<std::uint16_t>(std::stoi(endpoint.substr(10)));
      note(*ready);
    }
    drain_ = std::thread([this] {
      while (!stop_) {
        if (auto m = ns_->receive()) note(*m);
      }
    });
  }
  daemon_process(const daemon_process&) = delete;
  daemon_process& operator=(const daemon_process&) = delete;
  ~daemon_process() {
    proc_.reset();  // SIGKILL if still running
    stop_ = true;
    drain_.join();
  }
  /// False when READY=1 with a listening address never came.
  [[nodiscard]] bool ready() const { return port != 0; }
  child_process& process() { return *proc_; }
  /// Every STATUS= line received so far.
  std::vector<std::string> statuses() const {
    std::lock_guard lock(mutex_);
    return statuses_;
  }

  std::string endpoint;    ///< "127.0.0.1:PORT" from READY=1; empty when it never came
  std::uint16_t port = 0;  ///< its port; 0 when it never came

 private:
  void note(const std::string& m) {
    const auto at = m.find("STATUS=");
    if (at == std::string::npos) return;
    std::lock_guard lock(mutex_);
    statuses_.push_back(m.substr(at + 7, m.find('\n', at) - (at + 7)));
  }
  std::unique_ptr<notify_socket> ns_;
  std::unique_ptr<child_process> proc_;
  mutable std::mutex mutex_;
  std::vector<std::string> statuses_;
  std::atomic<bool> stop_{false};
  std::thread drain_;
};

}  // namespace knotstream::test
