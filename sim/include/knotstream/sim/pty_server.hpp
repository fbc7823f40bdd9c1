#pragma once
/// \file
/// pty_server: the imperative shell of knotstream-sim. Makes a pseudo-terminal, moves bytes
/// between it and a device_model on the caller's thread, paces frames with the steady clock and
/// carries out stalls and unplugs (closing the pty, removing the link, then a new pty).

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>

#include "knotstream/sim/device_model.hpp"

namespace knotstream::sim {

struct pty_options {
  std::filesystem::path link;  ///< symlink kept pointing at the current tty (empty: none)
  /// Called once on run()'s thread when a non-looping recording has sent its last frame.
  std::function<void()> on_end;
};

class pty_server {
 public:
  /// Opens the first pty (throws std::system_error when the system has none to give).
  pty_server(device_model& model, pty_options options);
  ~pty_server();
  pty_server(const pty_server&) = delete;
  pty_server& operator=(const pty_server&) = delete;

  /// Path of the current slave tty (/dev/pts/N). Thread-safe.
  [[nodiscard]] std::string tty_path() const;
  /// The path a driver should open: the link when there is one, else tty_path().
  [[nodiscard]] std::string device_path() const;
  /// Serve until stop() (from any thread). After the end of a non-looping recording it goes on
  /// answering commands (start is refused: device_model::ended()). Only this thread touches the
  /// model while it runs.
  void run();
  /// Ask run() to return; thread-safe.
  void stop() { stop_.store(true); }
  /// Counts of a finished run are read from the model after run() returned.

 private:
  void open_pty();
  void close_pty();

  device_model& model_;
  pty_options options_;
  int master_ = -1;
  int slave_ = -1;  // held open so that the master never sees a hang-up while no driver is attached
  mutable std::mutex path_mutex_;
  std::string tty_path_;
  std::atomic<bool> stop_{false};
};

}  // namespace knotstream::sim
