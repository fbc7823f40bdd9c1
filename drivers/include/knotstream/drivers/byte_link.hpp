#pragma once
/// \file
/// byte_link: a bidirectional byte pipe to a device (a serial tty, a USB bulk pair, or a scripted
/// fake in tests). device_source runs the protocol above it; everything the link does not do —
/// reassembly, handshake, reconnect policy — is therefore tested once, with a fake link.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "knotstream/core/result.hpp"

namespace knotstream::drivers {

/// Used from one thread at a time (the device_source thread). Implementations may own threads.
class byte_link {
 public:
  virtual ~byte_link() = default;
  /// Open (or reopen after close()). An error says what the user should do (no device → which
  /// one was looked for; permission denied → the udev rule). Never throws.
  virtual result<void> open() = 0;
  /// Close; idempotent.
  virtual void close() = 0;
  /// Wait up to `timeout` for bytes: the number read (0 on timeout), or an error when the device
  /// went away (the link is then to be closed and reopened).
  virtual result<std::size_t> read(std::span<std::uint8_t> buffer, std::chrono::milliseconds timeout) = 0;
  /// Write all bytes (a command), or an error when the device went away.
  virtual result<void> write(std::span<const std::uint8_t> bytes) = 0;
  /// Serial line rate in baud for the bandwidth check; 0 for a link without that limit (USB).
  [[nodiscard]] virtual std::uint32_t baud() const = 0;
  /// "serial /dev/ttyUSB0 @ 921600 baud", "usb 1d50:6188", ...
  [[nodiscard]] virtual std::string describe() const = 0;
  /// Device-arrival notices (USB hotplug). From now on `on_arrival` is called, on a thread of the
  /// link's (libusb's event thread), whenever a device this link would open appears; it must be
  /// quick, must not block and must not throw: it only wakes the reconnect logic, which then
  /// calls open() on its own thread. An empty function stops the notices: once that call
  /// returns, the previous function is never called again. Returns true when the link delivers
  /// notices; false (the default, and where hotplug is unsupported) when the owner must poll
  /// open() with backoff. Not called concurrently with the other members.
  virtual bool watch_arrivals(std::function<void()> on_arrival) {
    (void)on_arrival;
    return false;
  }
};

}  // namespace knotstream::drivers
