// (c) The network cut: a TCP proxy between the recorder and knotstreamd closes every connection
// through it at seeded random times. The recorder reconnects and resumes each time; its recording
// equals that of a recorder connected directly, and decodes within the bound.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <random>

#include "fault_support.hpp"

namespace knotstream::faults {
namespace {

// A one-thread TCP relay 127.0.0.1:port() -> 127.0.0.1:upstream. cut() closes every relayed
// connection (both sides) at once, as a network failure would.
class cutting_proxy {
 public:
  explicit cutting_proxy(std::uint16_t upstream) : upstream_(upstream) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(listen_fd_, 16) != 0)
      throw std::runtime_error("proxy: bind/listen");
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { run(); });
  }
  cutting_proxy(const cutting_proxy&) = delete;
  cutting_proxy& operator=(const cutting_proxy&) = delete;
  ~cutting_proxy() {
    stop_ = true;
    thread_.join();
    for (auto& p : pairs_) close_pair(p);
    ::close(listen_fd_);
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  void cut() { cut_requests_ += 1; }
  /// Cuts that closed at least one live connection.
  [[nodiscard]] int effective_cuts() const { return effective_cuts_; }
  [[nodiscard]] int accepted() const { return accepted_; }

 private:
  struct pair_fds {
    int client = -1, server = -1;
  };
  static void close_pair(pair_fds& p) {
    if (p.client >= 0) ::close(p.client);
    if (p.server >= 0) ::close(p.server);
    p = {};
  }
  void run() {
    int cuts_done = 0;
    while (!stop_) {
      if (const int want = cut_requests_; want != cuts_done) {
        cuts_done = want;
        if (!pairs_.empty()) effective_cuts_ += 1;
        for (auto& p : pairs_) close_pair(p);
        pairs_.clear();
      }
      std::vector<pollfd> fds{{listen_fd_, POLLIN, 0}};
      for (const auto& p : pairs_) {
        fds.push_back({p.client, POLLIN, 0});
        fds.push_back({p.server, POLLIN, 0});
      }
      if (::poll(fds.data(), fds.size(), 20) <= 0) continue;
      // Only the pairs that were polled have entries in fds; one accepted now waits a round.
      const std::size_t polled = pairs_.size();
      if (fds[0].revents & POLLIN) accept_one();
      std::vector<pair_fds> keep;
      for (std::size_t i = polled; i < pairs_.size(); ++i) keep.push_back(pairs_[i]);
      for (std::size_t i = 0; i < polled; ++i) {
        auto& p = pairs_[i];
        const bool ok =
            relay(fds[1 + 2 * i], p.client, p.server) && relay(fds[2 + 2 * i], p.server, p.client);
        if (ok)
          keep.push_back(p);
        else
          close_pair(p);
      }
      pairs_ = std::move(keep);
    }
  }
  void accept_one() {
    const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) return;
    const int s = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(upstream_);
    if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(c);
      ::close(s);
      return;
    }
    accepted_ += 1;
    pairs_.push_back({c, s});
  }
  // Blocking writes are fine here: the recorder reads promptly, and the daemon never waits.
  static bool relay(const pollfd& p, int from, int to) {
    if ((p.revents & (POLLIN | POLLHUP | POLLERR)) == 0) return true;
    char buf[65536];
    const ssize_t n = ::read(from, buf, sizeof buf);
    if (n <= 0) return false;
    for (ssize_t off = 0; off < n;) {
      const ssize_t k = ::send(to, buf + off, static_cast<std::size_t>(n - off), MSG_NOSIGNAL);
      if (k <= 0) return false;
      off += k;
    }
    return true;
  }

  std::uint16_t upstream_;
  int listen_fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> cut_requests_{0};
  std::atomic<int> effective_cuts_{0};
  std::atomic<int> accepted_{0};
  std::vector<pair_fds> pairs_;  // the proxy thread's
  std::thread thread_;
};

TEST(NetworkCut, ConnectionsClosedAtRandomTimesTheRecorderResumesToTheSameRecording) {
  KNOTSTREAM_REQUIRE_CORPUS();
  test::watchdog w(100s, "NetworkCut.ConnectionsClosedAtRandomTimes...");
  temp_dir dir("network-cut");
  // BTS gait, 22 markers at 100 Hz with many long gaps: a 6.8 s session at its own rate.
  const auto path = corpus_file("BTS.c3d");
  const auto& source = load_source(path);
  daemon_process d(KNOTSTREAMD_PATH, {"--replay", path.string(), "--paced", "true", "--loop", "false", "--port", "0",
                    "--error-bound", "1mm", "--retention", "60s", "--log-level", "warn"},
                   dir / "daemon.log");
  ASSERT_TRUE(d.ready()) << read_text(dir / "daemon.log");
  cutting_proxy proxy(d.port);
  const std::string direct = dir / "direct.knrec", cut = dir / "through-proxy.knrec";
  auto a = start_recorder(d.endpoint, direct);
  auto b = start_recorder("127.0.0.1:" + std::to_string(proxy.port()), cut);
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> pause_ms(200, 600);
  const auto t0 = std::chrono::steady_clock::now();
  int cuts = 0;
  while (std::chrono::steady_clock::now() - t0 < 5500ms) {
    // The fault: a cut at a random (seeded) moment of the session, not a wait for anything.
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms(rng)));
    proxy.cut();
    ++cuts;
  }
  EXPECT_EQ(a->wait_exit(40s), 0);
  EXPECT_EQ(b->wait_exit(40s), 0);
  d.process().signal(SIGTERM);
  EXPECT_EQ(d.process().wait_exit(10s), 0);
  std::printf(
      "injected: %d cuts of every proxied connection, %d of them closing a live one; %d "
      "connections "
      "through the proxy\n",
      cuts, proxy.effective_cuts(), proxy.accepted());
  EXPECT_GE(proxy.effective_cuts(), 4);
  EXPECT_GE(proxy.accepted(), proxy.effective_cuts());  // a reconnect after each cut that hit

  const auto ra = recorded_session(direct), rb = recorded_session(cut);
  ASSERT_FALSE(ra.empty());
  EXPECT_TRUE(std::holds_alternative<protocol::end>(ra.back().body));
  EXPECT_EQ(ra.size(), rb.size());
  EXPECT_TRUE(ra == rb) << "the recording through the cut network differs from the direct one";
  const auto acc = account_replay(rb, source);
  expect_nothing_lost_silently(acc, "recording through the proxy");
  ASSERT_TRUE(acc.end.has_value());
  EXPECT_EQ(acc.end->frames_in, source.frames);
  EXPECT_EQ(acc.frame_end - acc.first_frame, source.frames);
}

}  // namespace
}  // namespace knotstream::faults
