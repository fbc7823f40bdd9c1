#include "daemon_process.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace knotstream::bench {

std::optional<proc_sample> read_proc(pid_t pid) {
  const std::string dir = "/proc/" + std::to_string(pid);
  std::ifstream stat(dir + "/stat");
  std::string line;
  if (!stat || !std::getline(stat, line)) return std::nullopt;
  // The command name (field 2) is in parentheses and may contain spaces: parse after its ')'.
  const auto close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  std::vector<std::string> f;  // f[0] is field 3 (state)
  while (rest >> field) f.push_back(field);
  if (f.size() < 13) return std::nullopt;
  static const double tick = double(::sysconf(_SC_CLK_TCK));
  proc_sample s;
  s.cpu_user_s = double(std::stoull(f[11])) / tick;  // field 14, utime
  s.cpu_sys_s = double(std::stoull(f[12])) / tick;   // field 15, stime
  std::ifstream status(dir + "/status");
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_kib = std::stoull(line.substr(6));
    if (line.rfind("Threads:", 0) == 0) s.threads = std::stoull(line.substr(8));
  }
  return s;
}

daemon_process::daemon_process(const std::string& exe, const std::vector<std::string>& args,
                               int cpu) {
  notify_path_ =
      (std::filesystem::temp_directory_path() / ("e2e-notify-" + std::to_string(::getpid())))
          .string();
  ::unlink(notify_path_.c_str());
  notify_fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, notify_path_.c_str(), sizeof a.sun_path - 1);
  if (notify_fd_ < 0 || ::bind(notify_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    throw std::runtime_error("cannot bind the notify socket " + notify_path_);
  }
  timeval tv{0, 100'000};
  ::setsockopt(notify_fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);

  std::vector<std::string> argv_s{exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::string env = "NOTIFY_SOCKET=" + notify_path_;
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    if (cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpu, &set);
      (void)::sched_setaffinity(0, sizeof set, &set);
    }
    ::putenv(env.data());
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
}

daemon_process::~daemon_process() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  if (notify_fd_ >= 0) ::close(notify_fd_);
  ::unlink(notify_path_.c_str());
}

std::uint16_t daemon_process::wait_ready(std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      throw std::runtime_error("knotstreamd exited before it was ready (status " +
                               std::to_string(status) + ")");
    }
    char buf[4096];
    const ssize_t n = ::recv(notify_fd_, buf, sizeof buf, 0);
    if (n <= 0) continue;
    const std::string m(buf, std::size_t(n));
    if (m.find("READY=1") == std::string::npos) continue;
    const std::string key = "listening on 127.0.0.1:";
    const auto at = m.find(key);
    if (at == std::string::npos) throw std::runtime_error("knotstreamd's READY has no port: " + m);
    // Nothing more is read from it: close it rather than let its queue fill (the daemon's STATUS
    // messages then fail at once instead of piling up unread).
    ::close(notify_fd_);
    notify_fd_ = -1;
    ::unlink(notify_path_.c_str());
    return static_cast<std::uint16_t>(std::stoul(m.substr(at + key.size())));
  }
  throw std::runtime_error("knotstreamd was not ready in time");
}

int daemon_process::terminate(std::chrono::milliseconds limit) {
  if (pid_ <= 0) return -1;
  ::kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return -1;
}

}  // namespace knotstream::bench
