// loopback_floor: what this machine's scheduler and loopback TCP cost on their own, in the shape
// of e2e_bench's stress scenario, with no knotstream code in the path (docs/performance.md,
// "The platform's floor"). One sender thread, pinned like knotstreamd, wakes on an absolute timer
// every tick (1 ms: the daemon's replay wakes for every frame) and every `send_every` ticks writes
// one message of `bytes` to each of N loopback TCP connections (TCP_NODELAY). Receiver threads,
// pinned off the sender's CPU like e2e_bench's io threads, wait in epoll and read. Reported: the
// time from the tick's scheduled instant to each message's receipt (the "to receipt" figure of
// e2e_bench without encoding, logging or protocol), and how long the sender's fan-out of one tick
// took.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sched.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "report.hpp"

namespace {

using knotstream::bench::distribution;
using knotstream::bench::summarize;

struct options {
  std::size_t clients = 32;
  double tick_hz = 1000;
  unsigned send_every = 10;
  std::size_t bytes = 180;
  double duration_s = 20;
  std::size_t receiver_threads = 2;
  int sender_cpu = 0;
};

std::int64_t now_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return std::int64_t(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

void pin_to(const std::vector<int>& cpus) {
  if (cpus.empty()) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : cpus) CPU_SET(c, &set);
  (void)::sched_setaffinity(0, sizeof set, &set);
}

/// A file descriptor closed on destruction.
struct fd_guard {
  int fd = -1;
  explicit fd_guard(int f) : fd(f) {
    if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  }
  fd_guard(fd_guard&& o) noexcept : fd(o.fd) { o.fd = -1; }
  fd_guard(const fd_guard&) = delete;
  fd_guard& operator=(const fd_guard&) = delete;
  fd_guard& operator=(fd_guard&&) = delete;
  ~fd_guard() {
    if (fd >= 0) ::close(fd);
  }
};

void no_delay(int fd) {
  int one = 1;
  (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

/// N connected pairs on 127.0.0.1: senders[i] writes to receivers[i].
void connect_pairs(std::size_t n, std::vector<fd_guard>& senders, std::vector<fd_guard>& receivers) {
  fd_guard listener(::socket(AF_INET, SOCK_STREAM, 0));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (::bind(listener.fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listener.fd, int(n) + 1) != 0 ||
      ::getsockname(listener.fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0)
    throw std::runtime_error(std::string("listen: ") + std::strerror(errno));
  for (std::size_t i = 0; i < n; ++i) {
    receivers.emplace_back(::socket(AF_INET, SOCK_STREAM, 0));
    if (::connect(receivers.back().fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
      throw std::runtime_error(std::string("connect: ") + std::strerror(errno));
    senders.emplace_back(::accept(listener.fd, nullptr, nullptr));
    no_delay(senders.back().fd);
    no_delay(receivers.back().fd);
  }
}

/// One receiver thread: its connections, each message's latency from the stamp it carries.
void receive(const std::vector<int>& fds, std::size_t bytes, std::size_t messages_each,
             const std::vector<int>& cpus, std::vector<double>& latency_us) {
  pin_to(cpus);
  fd_guard ep(::epoll_create1(0));
  std::vector<std::vector<std::uint8_t>> pending(fds.size());
  for (std::size_t i = 0; i < fds.size(); ++i) {
    epoll_event e{};
    e.events = EPOLLIN;
    e.data.u64 = i;
    (void)::epoll_ctl(ep.fd, EPOLL_CTL_ADD, fds[i], &e);
  }
  std::size_t remaining = fds.size() * messages_each;
  std::vector<std::uint8_t> buf(64 * 1024);
  std::vector<epoll_event> events(64);
  while (remaining > 0) {
    const int k = ::epoll_wait(ep.fd, events.data(), int(events.size()), 1000);
    if (k < 0 && errno != EINTR) throw std::runtime_error("epoll_wait failed");
    for (int j = 0; j < k; ++j) {
      const std::size_t i = events[std::size_t(j)].data.u64;
      for (;;) {
        const ssize_t r = ::recv(fds[i], buf.data(), buf.size(), MSG_DONTWAIT);
        if (r <= 0) break;
        const std::int64_t t = now_ns();
        auto& p = pending[i];
        p.insert(p.end(), buf.begin(), buf.begin() + r);
        std::size_t at = 0;
        for (; p.size() - at >= bytes; at += bytes) {
          std::int64_t stamp = 0;
          std::memcpy(&stamp, p.data() + at, sizeof stamp);
          latency_us.push_back(double(t - stamp) / 1e3);
          if (remaining > 0) --remaining;
        }
        p.erase(p.begin(), p.begin() + std::ptrdiff_t(at));
      }
    }
    if (k == 0) break;  // a second with nothing: the sender is gone
  }
}

void print(const char* what, const distribution& d) {
  std::printf("  %-32s p50 %.3f p99 %.3f p99.9 %.3f max %.3f ms (%llu)\n", what, d.p50 / 1e3,
              d.p99 / 1e3, d.p999 / 1e3, d.max / 1e3, static_cast<unsigned long long>(d.count));
}

int run(const options& o) {
  if (o.clients == 0 || o.bytes < sizeof(std::int64_t) || o.tick_hz <= 0 || o.send_every == 0)
    throw std::runtime_error("need clients >= 1, bytes >= 8, tick-hz > 0, send-every >= 1");
  const unsigned ncpu = std::max(1u, std::thread::hardware_concurrency());
  std::vector<int> sender_cpus, receiver_cpus;
  if (o.sender_cpu >= 0 && ncpu >= 2) {
    sender_cpus.push_back(o.sender_cpu);
    for (unsigned c = 0; c < ncpu; ++c)
      if (int(c) != o.sender_cpu) receiver_cpus.push_back(int(c));
  }
  std::vector<fd_guard> senders, receivers;
  connect_pairs(o.clients, senders, receivers);

  const auto tick_ns = std::int64_t(1e9 / o.tick_hz);
  const auto ticks = std::int64_t(o.duration_s * o.tick_hz);
  const std::size_t messages_each = std::size_t(ticks / o.send_every);
  const std::size_t nthreads = std::clamp<std::size_t>(o.receiver_threads, 1, o.clients);
  std::vector<std::vector<double>> latency(nthreads);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < nthreads; ++t) {
    std::vector<int> mine;
    for (std::size_t i = t; i < o.clients; i += nthreads) mine.push_back(receivers[i].fd);
    threads.emplace_back([&, t, mine] { receive(mine, o.bytes, messages_each, receiver_cpus, latency[t]); });
  }

  pin_to(sender_cpus);
  std::vector<std::uint8_t> message(o.bytes, 0x5a);
  std::vector<double> fan_out_us;
  std::int64_t at = now_ns() + 100'000'000;
  for (std::int64_t k = 1; k <= ticks; ++k) {
    at += tick_ns;
    const timespec ts{time_t(at / 1'000'000'000), long(at % 1'000'000'000)};
    while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    if (k % o.send_every != 0) continue;
    std::memcpy(message.data(), &at, sizeof at);
    const std::int64_t begin = now_ns();
    for (auto& s : senders) {
      std::size_t off = 0;
      while (off < message.size()) {
        const ssize_t w = ::send(s.fd, message.data() + off, message.size() - off, MSG_NOSIGNAL);
        if (w <= 0) throw std::runtime_error(std::string("send: ") + std::strerror(errno));
        off += std::size_t(w);
      }
    }
    fan_out_us.push_back(double(now_ns() - begin) / 1e3);
  }
  for (auto& t : threads) t.join();
  std::vector<double> all;
  for (auto& l : latency) all.insert(all.end(), l.begin(), l.end());

  std::printf("loopback_floor: %zu clients, %g Hz ticks, %zu B every %u ticks, %g s, %zu receiver "
              "threads, sender on CPU %d\n",
              o.clients, o.tick_hz, o.bytes, o.send_every, o.duration_s, nthreads,
              sender_cpus.empty() ? -1 : sender_cpus.front());
  print("tick -> received", summarize(all));
  print("fan-out (all sends of a tick)", summarize(fan_out_us));
  const std::size_t expected = messages_each * o.clients;
  if (all.size() != expected) {
    std::fprintf(stderr, "loopback_floor: received %zu of %zu messages\n", all.size(), expected);
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  options o;
  CLI::App app{"loopback_floor: this machine's scheduling + loopback TCP latency alone, in the "
               "shape of e2e_bench's stress scenario (docs/performance.md)"};
  app.add_option("--clients", o.clients, "connections written on every send");
  app.add_option("--tick-hz", o.tick_hz, "sender wake-ups per second (the frame rate)");
  app.add_option("--send-every", o.send_every, "ticks between sends (the batch, in frames)");
  app.add_option("--bytes", o.bytes, "bytes per message (stress: a KNOTS record is about 180)");
  app.add_option("--duration", o.duration_s, "seconds");
  app.add_option("--receiver-threads", o.receiver_threads, "epoll threads reading the connections");
  app.add_option("--sender-cpu", o.sender_cpu,
                 "pin the sender here and the receivers elsewhere (-1: no pinning)");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "loopback_floor: error: %s\n", e.what());
    return 2;
  }
}
