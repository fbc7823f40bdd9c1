#include "knotstream/daemon/notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace knotstream::daemon {

notifier::notifier() {
  const char* sock = std::getenv("NOTIFY_SOCKET");
  if (sock == nullptr || (sock[0] != '/' && sock[0] != '@') || std::strlen(sock) >= sizeof(sockaddr_un::sun_path)) return;
  path_ = sock;
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (const char* usec = std::getenv("WATCHDOG_USEC")) {
    const char* pid = std::getenv("WATCHDOG_PID");
    const long long us = std::atoll(usec);
    if (us > 0 && (pid == nullptr || std::atoll(pid) == static_cast<long long>(::getpid()))) {
      watchdog_ = std::chrono::microseconds(us);
    }
  }
}

notifier::~notifier() {
  if (fd_ >= 0) ::close(fd_);
}

bool notifier::send(const std::string& state) {
  if (fd_ < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path_.data(), path_.size());
  socklen_t len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + path_.size());
  if (path_[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  else len += 1;                                  // include the terminating zero
  // MSG_DONTWAIT: a datagram to a receiver that does not read blocks once its queue is full
  // (net.unix.max_dgram_qlen, 10 by default); this runs on the capture loop, which must not wait.
  const ssize_t n = ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL | MSG_DONTWAIT,
                             reinterpret_cast<const sockaddr*>(&addr), len);
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) ++dropped_;
  return n == static_cast<ssize_t>(state.size());
}

}  // namespace knotstream::daemon
