#pragma once
/// \file
/// serial_link: a byte_link over a tty (termios, raw 8N1, any baud rate Linux accepts, including
/// non-standard ones such as 12 Mbaud through termios2). A disappearing tty (USB-serial adapter
/// pulled out, emulator unplug) reads as "gone"; device_source reopens it.

#include <cstdint>
#include <memory>
#include <string>

#include "knotstream/drivers/byte_link.hpp"

namespace knotstream::drivers {

struct serial_options {
  std::string path;            ///< /dev/ttyUSB0, /dev/serial/by-id/..., or the emulator's link
  std::uint32_t baud = 921600; ///< line rate
};

/// A serial byte_link. Never throws.
[[nodiscard]] std::unique_ptr<byte_link> make_serial_link(serial_options options);

}  // namespace knotstream::drivers
