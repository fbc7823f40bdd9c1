#include "knotstream/client/byte_sink.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace knotstream::client {
namespace {

error io_error(const std::string& what, const std::filesystem::path& path, int err) {
  return make_error(what + " " + path.string() + ": " + std::strerror(err));
}

result<std::unique_ptr<file_sink>> open_sink(const std::filesystem::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_WRONLY | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return io_error((flags & O_CREAT) != 0 ? "cannot create" : "cannot open", path, errno);
  return std::make_unique<file_sink>(fd, path);
}

}  // namespace

result<std::unique_ptr<file_sink>> file_sink::create(const std::filesystem::path& path) {
  return open_sink(path, O_CREAT | O_TRUNC);
}

result<std::unique_ptr<file_sink>> file_sink::append_to(const std::filesystem::path& path) {
  return open_sink(path, 0);
}

file_sink::~file_sink() {
  if (fd_ >= 0) ::close(fd_);
}

byte_sink::write_result file_sink::write(std::span<const std::uint8_t> bytes) {
  write_result r;
  if (fd_ < 0) {
    r.failure = make_error("writing " + path_.string() + ": closed");
    return r;
  }
  while (r.written < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + r.written, bytes.size() - r.written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // A full disk (ENOSPC, EDQUOT), a file size limit (EFBIG): what was written is kept.
      r.failure = io_error("writing", path_, n < 0 ? errno : ENOSPC);
      break;
    }
    r.written += static_cast<std::size_t>(n);
  }
  return r;
}

result<void> file_sink::truncate(std::uint64_t size) {
  if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) return io_error("cannot truncate", path_, errno);
  return {};
}

result<void> file_sink::sync() {
  if (::fsync(fd_) != 0) return io_error("fsync of", path_, errno);
  return {};
}

result<void> file_sink::close() {
  if (fd_ < 0) return {};
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) return io_error("closing", path_, errno);
  return {};
}

}  // namespace knotstream::client
