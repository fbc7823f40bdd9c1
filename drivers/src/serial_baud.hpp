#pragma once
// Setting a baud rate that has no Bxxx constant needs termios2 (BOTHER), whose header clashes
// with <termios.h>; it therefore lives in its own translation unit.

#include <cstdint>

namespace knotstream::drivers::detail {

/// Set input and output speed of `fd` to `baud` with TCSETS2/BOTHER. Returns 0 or an errno.
int set_custom_baud(int fd, std::uint32_t baud);

}  // namespace knotstream::drivers::detail
