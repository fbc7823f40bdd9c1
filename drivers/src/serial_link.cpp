#include "knotstream/drivers/serial_link.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "serial_baud.hpp"

namespace knotstream::drivers {

namespace {

speed_t standard_speed(std::uint32_t baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1152000: return B1152000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 2500000: return B2500000;
    case 3000000: return B3000000;
    case 3500000: return B3500000;
    case 4000000: return B4000000;
    default: return B0;
  }
}

class serial_link final : public byte_link {
 public:
  explicit serial_link(serial_options o) : o_(std::move(o)) {}
  ~serial_link() override { close(); }

  result<void> open() override {
    close();
    const int fd = ::open(o_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      const int e = errno;
      if (e == ENOENT || e == ENXIO || e == ENODEV)
        return make_error("no serial device at " + o_.path + ": is the adapter plugged in (or knotstream-sim running)?");
      if (e == EACCES || e == EPERM)
        return make_error("permission denied opening " + o_.path +
                          ": add the daemon's user to the tty's group (dialout) or install the udev rule "
                          "(docs/device.md §5)");
      if (e == EBUSY) return make_error(o_.path + " is busy: another program holds it");
      return make_error("cannot open " + o_.path + ": " + std::strerror(e));
    }
    termios t{};
    if (::tcgetattr(fd, &t) != 0) {
      const int e = errno;
      ::close(fd);
      return make_error(o_.path + " is not a tty: " + std::strerror(e));
    }
    ::cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cflag &= ~tcflag_t(CSTOPB | CRTSCTS);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    const speed_t sp = standard_speed(o_.baud);
    if (sp != B0) ::cfsetspeed(&t, sp);
    if (::tcsetattr(fd, TCSANOW, &t) != 0) {
      const int e = errno;
      ::close(fd);
      return make_error("cannot configure " + o_.path + ": " + std::strerror(e));
    }
    if (sp == B0) {
      if (const int e = detail::set_custom_baud(fd, o_.baud); e != 0) {
        ::close(fd);
        return make_error("the serial driver of " + o_.path + " refuses " + std::to_string(o_.baud) +
                          " baud: " + std::strerror(e));
      }
    }
    fd_ = fd;
    return {};
  }

  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  result<std::size_t> read(std::span<std::uint8_t> buffer, std::chrono::milliseconds timeout) override {
    if (fd_ < 0) return make_error("not open");
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r < 0) return errno == EINTR ? result<std::size_t>(std::size_t{0}) : make_error(std::string("poll: ") + std::strerror(errno));
    if (r == 0) return std::size_t{0};
    const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return std::size_t{0};
    if (n == 0 || (p.revents & (POLLHUP | POLLERR)))
      return make_error("the tty hung up (adapter unplugged?)");
    return make_error(std::string("read failed: ") + std::strerror(errno) + " (adapter unplugged?)");
  }

  result<void> write(std::span<const std::uint8_t> bytes) override {
    if (fd_ < 0) return make_error("not open");
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EAGAIN) {
        pollfd p{fd_, POLLOUT, 0};
        if (::poll(&p, 1, 1000) <= 0) return make_error("write to " + o_.path + " timed out");
        continue;
      }
      return make_error(std::string("write failed: ") + std::strerror(errno));
    }
    return {};
  }

  std::uint32_t baud() const override { return o_.baud; }
  std::string describe() const override { return "serial " + o_.path + " @ " + std::to_string(o_.baud) + " baud"; }

 private:
  serial_options o_;
  int fd_ = -1;
};

}  // namespace

std::unique_ptr<byte_link> make_serial_link(serial_options options) {
  return std::make_unique<serial_link>(std::move(options));
}

}  // namespace knotstream::drivers
