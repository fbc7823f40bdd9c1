#include "knotstream/daemon/spool.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::daemon {

spool::spool(std::filesystem::path directory, std::uint64_t rotate_bytes, std::chrono::seconds rotate_interval,
             std::string name_prefix)
    : dir_(std::move(directory)), rotate_bytes_(rotate_bytes), rotate_interval_(rotate_interval),
      prefix_(std::move(name_prefix)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_)) {
    throw std::runtime_error("spool.directory: cannot use " + dir_.string() + ": " +
                             (ec ? ec.message() : std::string("not a directory")));
  }
  if (::access(dir_.c_str(), W_OK) != 0) {
    throw std::runtime_error("spool.directory: " + dir_.string() + " is not writable: " + std::strerror(errno));
  }
}

spool::~spool() {
  close();
  for (auto& f : files_) {
    if (f.fd >= 0) ::close(f.fd);
  }
}

void spool::append(const logged_record& r, clock::time_point now) {
  if (closed_) return;
  if (r.kind == record_kind::descriptor) {
    descriptor_ = r.bytes;
    descriptor_seq_ = r.seq;
    if (!open_) return;  // written at the head of the next file
  }
  if (r.kind == record_kind::sync) {
    const bool rotate = open_ && (file_size_ >= rotate_bytes_ || now - opened_at_ >= rotate_interval_);
    if (!open_ || rotate) open_new(r, now);
    if (!open_) {
      status_.records_lost += 1;
      return;
    }
  }
  if (!open_) {
    if (r.kind != record_kind::descriptor) status_.records_lost += 1;
    return;
  }
  auto& f = files_.back();
  if (f.offsets.empty()) f.first_seq = r.seq;
  if (f.first_seq + f.offsets.size() != r.seq) return;  // already indexed (the head DESCRIPTOR)
  f.offsets.push_back(file_size_);
  f.sizes.push_back(static_cast<std::uint32_t>(r.size()));
  buffer_.insert(buffer_.end(), r.bytes->begin(), r.bytes->end());
  file_size_ += r.size();
}

void spool::open_new(const logged_record& sync_record, clock::time_point now) {
  if (open_) {
    write_buffer();
    if (open_) {
      ::fdatasync(files_.back().fd);
      open_ = false;
    }
  }
  int fd = -1;
  std::filesystem::path path;
  for (int attempt = 0; attempt < 1000 && fd < 0; ++attempt) {
    char name[64];
    std::snprintf(name, sizeof name, "-%04llu.knrec", static_cast<unsigned long long>(status_.files + static_cast<std::uint64_t>(attempt)));
    path = dir_ / (prefix_ + name);
    fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    fail(errno);
    return;
  }
  status_.files += 1;
  status_.current_file = path;
  files_.push_back(file_index{path, fd, sync_record.seq, {}, {}, 0, 0, 0});
  open_ = true;
  opened_at_ = now;
  file_size_ = 0;
  buffer_.clear();
  protocol::encode_file_header(buffer_, 1);  // the spool holds the version 1 records it serves
  file_size_ = buffer_.size();
  auto& f = files_.back();
  if (descriptor_) {
    if (descriptor_seq_ + 1 == sync_record.seq) {
      // The session's start: the DESCRIPTOR is part of this file's contiguous records.
      f.first_seq = descriptor_seq_;
      f.offsets.push_back(file_size_);
      f.sizes.push_back(static_cast<std::uint32_t>(descriptor_->size()));
      buffer_.insert(buffer_.end(), descriptor_->begin(), descriptor_->end());
      file_size_ += descriptor_->size();
    } else {
      // A rotated file: the DESCRIPTOR again, and a SKIP to the SYNC, so it reads on its own.
      buffer_.insert(buffer_.end(), descriptor_->begin(), descriptor_->end());
      file_size_ += descriptor_->size();
      if (descriptor_seq_ + 1 < sync_record.seq) {
        protocol::skip s;
        s.seq_begin = descriptor_seq_ + 1;
        s.seq_end = sync_record.seq;
        s.reason = protocol::skip_reason::late_join;
        const std::size_t before = buffer_.size();
        (void)protocol::encode(s, buffer_);
        file_size_ += buffer_.size() - before;
      }
    }
  }
  f.head_bytes = file_size_;
  f.head_records = f.offsets.size();
  // Still unhealthy after a failure until this file's first write goes through (write_buffer):
  // on a full disk the new file is created, but nothing can be written to it.
}

void spool::write_buffer() {
  if (!open_ || buffer_.empty()) return;
  auto& f = files_.back();
  std::size_t done = 0;
  while (done < buffer_.size()) {
    const ssize_t n = ::write(f.fd, buffer_.data() + done, buffer_.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      f.flushed += done;
      fail(errno);
      return;
    }
    if (n == 0) {
      f.flushed += done;
      fail(ENOSPC);
      return;
    }
    done += static_cast<std::size_t>(n);
  }
  f.flushed += done;
  status_.bytes_written += done;
  buffer_.clear();
  status_.healthy = true;
}

void spool::fail(int err) {
  status_.healthy = false;
  status_.write_errors += 1;
  status_.last_error = std::strerror(err);
  buffer_.clear();
  if (open_) {
    // Keep only what reached the file whole; the rest is lost, and this file is never appended
    // to again (a partial record at its end is what a reader discards).
    auto& f = files_.back();
    std::size_t keep = 0;
    while (keep < f.offsets.size() && f.offsets[keep] + f.sizes[keep] <= f.flushed) ++keep;
    status_.records_lost += f.offsets.size() - keep;
    f.offsets.resize(keep);
    f.sizes.resize(keep);
    open_ = false;
    if (f.flushed < f.head_bytes || keep <= f.head_records) {
      // Not one record of its own reached the disk (a new file on a full disk): an empty file,
      // or a header and DESCRIPTOR alone, is not left behind.
      status_.records_lost += keep;
      ::close(f.fd);
      ::unlink(f.path.c_str());
      files_.pop_back();
      status_.files -= 1;
      status_.current_file.clear();
    }
  }
}

void spool::flush() { write_buffer(); }

void spool::close() {
  if (closed_) return;
  write_buffer();
  if (open_) {
    ::fdatasync(files_.back().fd);
    open_ = false;
  }
  closed_ = true;
}

bool spool::holds(std::uint64_t seq) const {
  for (const auto& f : files_) {
    if (seq >= f.first_seq && seq < f.first_seq + f.offsets.size()) return true;
  }
  return false;
}

std::uint64_t spool::read(std::uint64_t seq, std::uint64_t max_bytes, std::vector<std::uint8_t>& out) {
  for (std::size_t i = 0; i < files_.size(); ++i) {
    auto& f = files_[i];
    if (seq < f.first_seq || seq >= f.first_seq + f.offsets.size()) continue;
    // Records still in the buffer go to the file first: a reader is never served from memory
    // that is not on disk.
    if (open_ && i + 1 == files_.size() && !buffer_.empty()) {
      write_buffer();
      if (i >= files_.size()) return seq;  // the write failed and the file was removed
      if (seq >= f.first_seq + f.offsets.size()) return seq;
    }
    const std::size_t first = static_cast<std::size_t>(seq - f.first_seq);
    std::size_t last = first;
    std::uint64_t bytes = 0;
    while (last < f.offsets.size() && f.offsets[last] + f.sizes[last] <= f.flushed &&
           (last == first || bytes + f.sizes[last] <= max_bytes)) {
      bytes += f.sizes[last];
      ++last;
    }
    if (last == first) return seq;
    const std::size_t at = out.size();
    out.resize(at + static_cast<std::size_t>(bytes));
    std::size_t got = 0;
    while (got < bytes) {
      const ssize_t n = ::pread(f.fd, out.data() + at + got, bytes - got,
                                static_cast<off_t>(f.offsets[first] + got));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        out.resize(at);
        return seq;
      }
      got += static_cast<std::size_t>(n);
    }
    return seq + (last - first);
  }
  return seq;
}

}  // namespace knotstream::daemon
