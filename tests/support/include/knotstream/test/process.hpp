#pragma once
/// \file
/// Programs as black boxes, for the process-level integration tests (tests/daemon, tests/faults):
/// a child process that always dies with the test, the systemd notification socket knotstreamd
/// reports READY=1 and STATUS= on, and a watchdog that bounds a test from the inside.
/// Header-only, POSIX; nothing here knows the daemon's code.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/test/files.hpp"  // temp_dir, read_text: every process test needs them
#include "knotstream/test/wait.hpp"

namespace knotstream::test {

/// A program in a child process. SIGKILLed (and reaped) by the destructor if still running, and
/// also when the test process dies (PR_SET_PDEATHSIG), so no child outlives a crashed test.
/// Construct on the test's main thread: the death signal follows the thread that forked.
class child_process {
 public:
  /// Where the child's standard output and error go ("" = inherited).
  struct output {
    std::string stdout_path;
    std::string stderr_path;
  };

  /// Start `exe` with `args` and the extra environment entries `env` ("NAME=value").
  child_process(std::string exe, std::vector<std::string> args, std::vector<std::string> env = {},
                output out = {}) {
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      const auto redirect = [](const std::string& path, int fd) {
        if (path.empty()) return;
        const int f = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (f >= 0) {
          ::dup2(f, fd);
          ::close(f);
        }
      };
      redirect(out.stdout_path, 1);
      redirect(out.stderr_path, 2);
      for (auto& e : env) ::putenv(e.data());
      std::vector<char*> argv;
      argv.push_back(exe.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
  }
  child_process(const child_process&) = delete;
  child_process& operator=(const child_process&) = delete;
  ~child_process() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  /// The child's pid, -1 once it has been reaped.
  [[nodiscard]] pid_t pid() const { return pid_; }
  /// True until the child has exited (and been reaped by wait_exit or running).
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    return true;
  }
  /// Send a signal (no-op once reaped).
  void signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  /// The exit code (128 + signal when killed), or -1 if it is still running after `limit`.
  int wait_exit(std::chrono::milliseconds limit) {
    if (!eventually([this] { return !running(); }, limit, std::chrono::milliseconds(10))) return -1;
    return status_;
  }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

/// A fake service manager: the NOTIFY_SOCKET datagram socket (sd_notify(3)).
class notify_socket {
 public:
  notify_socket() {
    static std::atomic<int> next{0};
    path_ = (std::filesystem::temp_directory_path() /
             ("knotstream-notify-" + std::to_string(::getpid()) + "-" + std::to_string(next++)))
                .string();
    ::unlink(path_.c_str());
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error("bind notify socket");
    timeval tv{0, 200'000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  notify_socket(const notify_socket&) = delete;
  notify_socket& operator=(const notify_socket&) = delete;
  ~notify_socket() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  /// The socket's path, for NOTIFY_SOCKET=.
  [[nodiscard]] const std::string& path() const { return path_; }
  /// "NOTIFY_SOCKET=<path>", for a child's environment.
  [[nodiscard]] std::string env() const { return "NOTIFY_SOCKET=" + path_; }
  /// The next datagram, or nullopt after 200 ms without one.
  std::optional<std::string> receive() {
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }
  /// True when the socket's queue is full, so that a sender would block (net.unix.max_dgram_qlen
  /// datagrams unread). Probed with a non-blocking datagram "PROBE=1" from another socket, which
  /// joins the queue when there is room.
  [[nodiscard]] bool queue_full() const {
    const int probe = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (probe < 0) throw std::runtime_error("socket");
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    const ssize_t n = ::sendto(probe, "PROBE=1", 7, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&a), sizeof a);
    const int e = errno;
    ::close(probe);
    return n < 0 && (e == EAGAIN || e == EWOULDBLOCK);
  }
  /// Datagrams until one contains `what` (returned) or `limit` passes (nullopt).
  std::optional<std::string> wait_for(const std::string& what, std::chrono::milliseconds limit) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < limit) {
      if (auto m = receive(); m && m->find(what) != std::string::npos) return m;
    }
    return std::nullopt;
  }

 private:
  int fd_ = -1;
  std::string path_;
};

/// "... listening on 127.0.0.1:PORT; ..." (knotstreamd's STATUS=) -> "127.0.0.1:PORT", empty when
/// absent. (No std::regex: GCC 12 warns inside it under -O1 with the sanitizers.)
inline std::string listen_endpoint(const std::string& status) {
  const std::string key = "listening on 127.0.0.1:";
  const auto at = status.find(key);
  if (at == std::string::npos) return {};
  auto end = at + key.size();
  while (end < status.size() && std::isdigit(static_cast<unsigned char>(status[end]))) ++end;
  if (end == at + key.size()) return {};
  return status.substr(at + key.size() - 10, end - (at + key.size() - 10));
}

/// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then closed), for a
/// program that must listen on the same port across restarts.
inline std::uint16_t free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    throw std::runtime_error("bind 127.0.0.1:0");
  }
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

/// Bounds a test from the inside: if not destroyed within `limit`, prints `what` and ends the
/// test process (exit 124; children die with it through their death signal). ctest's TIMEOUT is
/// the outer bound; this one names the test that hung.
class watchdog {
 public:
  watchdog(std::chrono::seconds limit, std::string what) : what_(std::move(what)) {
    thread_ = std::thread([this, limit] {
      std::unique_lock lock(mutex_);
      if (!cv_.wait_for(lock, limit, [this] { return done_; })) {
        std::fprintf(stderr, "watchdog: %s did not finish within %lld s\n", what_.c_str(),
                     static_cast<long long>(limit.count()));
        std::fflush(stderr);
        std::_Exit(124);
      }
    });
  }
  watchdog(const watchdog&) = delete;
  watchdog& operator=(const watchdog&) = delete;
  ~watchdog() {
    {
      std::lock_guard lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

 private:
  std::string what_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

/// What a program that ran to completion printed, and how it exited.
struct run_result {
  int exit_code = -1;  ///< -1: still running after the limit (then killed)
  std::string out, err;
};

/// Run `exe` with `args` until it exits or `limit` passes (then it is killed), its standard
/// output and error captured in files of `dir`.
inline run_result run_to_exit(const std::string& exe, const temp_dir& dir, std::vector<std::string> args,
                              std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  static std::atomic<int> n{0};
  const int i = n++;
  const std::string out = dir / ("run-" + std::to_string(i) + ".out"), err = dir / ("run-" + std::to_string(i) + ".err");
  run_result r;
  {
    child_process p(exe, std::move(args), {}, {out, err});
    r.exit_code = p.wait_exit(limit);
  }
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

}  // namespace knotstream::test
