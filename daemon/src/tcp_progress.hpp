#pragma once
// tcp_progress: what the kernel knows of a TCP socket's delivery, for stall_watch. Its own
// translation unit: the kernel's <linux/tcp.h> (which has the counters glibc's <netinet/tcp.h>
// lacks) does not mix with the headers Asio includes.
#include <cstdint>
#include <optional>

namespace knotstream::daemon::net {

struct tcp_delivery {
  std::uint64_t outstanding = 0;   ///< bytes in the send queue: not sent yet, or sent and not acknowledged (SIOCOUTQ)
  std::uint64_t acknowledged = 0;  ///< bytes the peer acknowledged since the connection opened (tcpi_bytes_acked)
};

/// The socket `fd`'s delivery now; nullopt when the kernel does not say (not TCP, not Linux, an
/// old kernel).
std::optional<tcp_delivery> tcp_progress(int fd) noexcept;

}  // namespace knotstream::daemon::net
