#pragma once
/// \file
/// pty_server: the imperative shell of knotstream-sim. Makes a pseudo-terminal, moves bytes
/// between it and a device_model on the caller's thread, paces frames with the steady clock and
/// carries out stalls and unplugs (closing the pty, removing the link, then a new pty).

#include <atomic>
#include <cstdint>
#include <deque>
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
  // Delivery accounting of the current tty: a frame is delivered once the host has read all of
  // its bytes. Offsets count the bytes queued for this tty (frames and replies) from its opening.
  void frame_queued(std::uint64_t stream_end, std::uint64_t counter);
  void confirm_read();   // after a write: forget the frames the host has surely read
  void settle_tty();     // before the tty goes: the frames it did not read are undelivered

  struct queued_frame {
    std::uint64_t stream_end;  // offset just past its bytes
    std::uint64_t counter;
  };
  std::deque<queued_frame> in_flight_;  // sent on this tty, not yet known to be read
  std::uint64_t queued_ = 0;             // bytes queued for this tty
  std::uint64_t written_ = 0;            // of which written to it

  device_model& model_;
  pty_options options_;
  int master_ = -1;
  int slave_ = -1;  // held open so that the master never sees a hang-up while no driver is attached
  mutable std::mutex path_mutex_;
  std::string tty_path_;
  std::atomic<bool> stop_{false};
};

}  // namespace knotstream::sim
