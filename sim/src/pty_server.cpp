#include "knotstream/sim/pty_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <system_error>
#include <thread>
#include <vector>

namespace knotstream::sim {

namespace {

[[noreturn]] void throw_errno(const char* what) { throw std::system_error(errno, std::generic_category(), what); }

constexpr std::size_t k_max_pending = 4u << 20;  // beyond this the host is not reading: drop output

// More than a tty ever holds unread (the kernel's pty buffer limit is 640 KiB plus the line
// discipline's 4 KiB): a frame this far behind the bytes written has been read.
constexpr std::uint64_t k_tty_capacity = 1u << 20;

// Read everything the host has not read from the tty (before it is pulled): returns how many
// bytes that was. The kernel moves a write to the reader's queue asynchronously, so this reads
// until the tty stays empty for a moment.
std::uint64_t take_unread(int slave) {
  const int flags = ::fcntl(slave, F_GETFL);
  ::fcntl(slave, F_SETFL, flags | O_NONBLOCK);
  std::uint64_t taken = 0;
  std::uint8_t buf[4096];
  for (;;) {
    const ssize_t n = ::read(slave, buf, sizeof buf);
    if (n > 0) {
      taken += static_cast<std::uint64_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    pollfd p{slave, POLLIN, 0};
    if (::poll(&p, 1, 10) <= 0 || !(p.revents & POLLIN)) break;
  }
  ::fcntl(slave, F_SETFL, flags);
  return taken;
}

}  // namespace

void pty_server::frame_queued(std::uint64_t stream_end, std::uint64_t counter) {
  in_flight_.push_back({stream_end, counter});
}

void pty_server::confirm_read() {
  // (Not FIONREAD: it sees only the line discipline's queue, not the bytes still on their way
  // to it, so it would call frames read that are not.)
  while (!in_flight_.empty() && in_flight_.front().stream_end + k_tty_capacity <= written_) in_flight_.pop_front();
}

void pty_server::settle_tty() {
  // What the host has not read is taken out of the tty, so that it cannot read it any more: the
  // frames whose bytes were not all read before that point never reached it.
  const std::uint64_t unread = slave_ >= 0 ? take_unread(slave_) : 0;
  const std::uint64_t read = written_ > unread ? written_ - unread : 0;
  std::vector<std::uint64_t> lost;
  for (const auto& f : in_flight_)
    if (f.stream_end > read) lost.push_back(f.counter);
  if (!lost.empty()) model_.undelivered(lost);
  in_flight_.clear();
  queued_ = written_ = 0;
}

pty_server::pty_server(device_model& model, pty_options options) : model_(model), options_(std::move(options)) {
  open_pty();
}

pty_server::~pty_server() {
  close_pty();
}

void pty_server::open_pty() {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master_ < 0) throw_errno("posix_openpt");
  if (::grantpt(master_) != 0 || ::unlockpt(master_) != 0) throw_errno("grantpt/unlockpt");
  char name[128];
  if (::ptsname_r(master_, name, sizeof name) != 0) throw_errno("ptsname_r");
  slave_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave_ < 0) throw_errno("open pty slave");
  // Raw before any byte moves: no echo, no CR/LF translation, 8 bits.
  termios t{};
  if (::tcgetattr(slave_, &t) != 0) throw_errno("tcgetattr");
  ::cfmakeraw(&t);
  if (::tcsetattr(slave_, TCSANOW, &t) != 0) throw_errno("tcsetattr");
  {
    std::lock_guard lock(path_mutex_);
    tty_path_ = name;
  }
  if (!options_.link.empty()) {
    std::error_code ec;
    const auto tmp = options_.link.string() + ".new";
    std::filesystem::remove(tmp, ec);
    std::filesystem::create_symlink(name, tmp);
    std::filesystem::rename(tmp, options_.link);  // atomic: a driver never sees a half-made link
  }
}

void pty_server::close_pty() {
  if (!options_.link.empty()) {
    std::error_code ec;
    std::filesystem::remove(options_.link, ec);
  }
  if (slave_ >= 0) ::close(slave_);
  if (master_ >= 0) ::close(master_);
  slave_ = master_ = -1;
}

std::string pty_server::tty_path() const {
  std::lock_guard lock(path_mutex_);
  return tty_path_;
}

std::string pty_server::device_path() const {
  return options_.link.empty() ? tty_path() : options_.link.string();
}

void pty_server::run() {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto now_us = [&] {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(clock::now() - t0).count());
  };
  std::vector<std::uint8_t> pending;  // bytes for the host not yet written
  std::size_t pending_pos = 0;
  std::uint64_t hold_until_us = 0;     // stall: nothing is written before this
  std::vector<std::uint8_t> in(4096);
  std::vector<std::uint8_t> scratch;
  bool end_reported = false;

  while (!stop_.load()) {
    const std::uint64_t now = now_us();
    if (master_ < 0) {  // unplugged
      if (!model_.unplugged(now)) {
        open_pty();
        pending.clear();
        pending_pos = 0;
        continue;
      }
    }
    // Frames due: generate them (they are lost while unplugged; see device_model).
    while (model_.streaming() && model_.next_due_us() <= now) {
      scratch.clear();
      const std::uint64_t sent_before = model_.counters().frames_sent;
      const emit_action a = model_.emit_next(scratch);
      const bool sent = model_.counters().frames_sent != sent_before;
      if (master_ >= 0 && pending.size() - pending_pos + scratch.size() <= k_max_pending) {
        pending.insert(pending.end(), scratch.begin(), scratch.end());
        queued_ += scratch.size();
        if (sent) frame_queued(queued_, model_.last_frame().counter);
      } else if (sent) {
        const std::uint64_t c = model_.last_frame().counter;  // the host does not read: not delivered
        model_.undelivered(std::span(&c, 1));
      }
      if (a.stall_ms > 0) hold_until_us = now + std::uint64_t(a.stall_ms) * 1000;
      if (a.disconnect_ms > 0 && master_ >= 0) {
        settle_tty();
        close_pty();
        pending.clear();
        pending_pos = 0;
      }
    }

    if (model_.ended() && !end_reported) {
      end_reported = true;
      if (options_.on_end) options_.on_end();
    }

    // Wait for host bytes, room to write, or the next frame.
    std::uint64_t wake_us = now + 20'000;
    if (model_.streaming()) wake_us = std::min<std::uint64_t>(wake_us, model_.next_due_us());
    if (hold_until_us > now) wake_us = std::min(wake_us, hold_until_us);
    const int timeout_ms = wake_us > now ? static_cast<int>((wake_us - now + 999) / 1000) : 0;
    if (master_ < 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 5)));
      continue;
    }
    const bool want_write = pending_pos < pending.size() && now >= hold_until_us;
    pollfd pfd{master_, static_cast<short>(POLLIN | (want_write ? POLLOUT : 0)), 0};
    const int r = ::poll(&pfd, 1, timeout_ms);
    if (r < 0 && errno != EINTR) throw_errno("poll");
    if (r <= 0) continue;
    if (pfd.revents & POLLIN) {
      const ssize_t n = ::read(master_, in.data(), in.size());
      if (n > 0) {
        scratch.clear();
        model_.receive(std::span(in.data(), static_cast<std::size_t>(n)), now_us(), scratch);
        pending.insert(pending.end(), scratch.begin(), scratch.end());  // replies queue behind frames
        queued_ += scratch.size();
      }
    }
    if ((pfd.revents & POLLOUT) && pending_pos < pending.size()) {
      const ssize_t n = ::write(master_, pending.data() + pending_pos, pending.size() - pending_pos);
      if (n > 0) {
        pending_pos += static_cast<std::size_t>(n);
        written_ += static_cast<std::uint64_t>(n);
        confirm_read();
      }
      if (pending_pos == pending.size()) {
        pending.clear();
        pending_pos = 0;
      } else if (pending_pos > (1u << 20)) {
        pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(pending_pos));
        pending_pos = 0;
      }
    }
  }
  // Stopped: what the host has not read by now it never will.
  if (master_ >= 0) settle_tty();
}

}  // namespace knotstream::sim
