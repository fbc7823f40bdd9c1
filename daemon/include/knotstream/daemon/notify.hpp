#pragma once
/// \file
/// systemd notification (sd_notify(3)) without libsystemd: one datagram to $NOTIFY_SOCKET.
///
/// Not libsystemd's sd_notify: in Debian 12's libsystemd (252) it sends on a blocking socket, so
/// once a receiver stops reading (its queue holds net.unix.max_dgram_qlen datagrams, 10 by
/// default) the next call waits for it (measured: the 12th sd_notify(0, "WATCHDOG=1") to an
/// unread socket was still blocked 3 s later). This runs on the capture loop, which must never wait
/// (tests/daemon/process_test.cpp, AnUnreadNotifySocketNeverStallsTheLoop), so the datagram is
/// sent here with MSG_DONTWAIT and a full queue costs one message, counted in dropped().

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

namespace knotstream::daemon {

/// The service manager's notification socket, from the environment. Not thread-safe.
class notifier {
 public:
  /// Reads NOTIFY_SOCKET (a path, or "@name" for the abstract namespace) and WATCHDOG_USEC /
  /// WATCHDOG_PID. Without NOTIFY_SOCKET every call is a no-op.
  notifier();
  notifier(const notifier&) = delete;
  notifier& operator=(const notifier&) = delete;
  ~notifier();

  /// Send "READY=1", "STATUS=...", "WATCHDOG=1", "STOPPING=1" (lines joined by '\n').
  /// Returns false when there is no socket or the send failed (never throws). Never blocks: a
  /// receiver whose queue is full (it stopped reading) loses the message, counted in dropped().
  bool send(const std::string& state);
  /// Messages lost because the receiver's queue was full.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  [[nodiscard]] bool enabled() const noexcept { return fd_ >= 0; }
  /// The watchdog interval asked for by the unit (WatchdogSec=), if any and meant for us.
  [[nodiscard]] std::optional<std::chrono::microseconds> watchdog_interval() const noexcept { return watchdog_; }

 private:
  int fd_ = -1;
  std::uint64_t dropped_ = 0;
  std::string path_;
  std::optional<std::chrono::microseconds> watchdog_;
};

}  // namespace knotstream::daemon
