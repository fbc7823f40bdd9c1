#pragma once
/// \file
/// spool: the session written to local disk in the recording format (docs/protocol.md §7), so a
/// network outage or a recorder crash loses nothing, and the store a lagging recorder is served
/// from once it falls behind the in-memory retention log.
///
/// Files rotate by size and age, always at a SYNC, and each file starts with the DESCRIPTOR in
/// force (and a SKIP up to the SYNC) so that it reads on its own. Records are buffered and
/// written at the flush interval; a write error (disk full) is reported through status() and
/// the spool goes on with a new file at the next SYNC; a file that got none of its records onto
/// the disk is removed, and the spool is healthy again only once a write succeeds. Capture never
/// waits for it. Not
/// thread-safe: owned by the io_context thread. File I/O is plain POSIX, synchronous.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "knotstream/daemon/retention_log.hpp"

namespace knotstream::daemon {

/// What the spool reports for STATUS=, STATS and metrics.
struct spool_status {
  bool healthy = true;           ///< false after a write error, until a write succeeds again
  std::string last_error;        ///< e.g. "No space left on device" (empty: none)
  std::uint64_t write_errors = 0;
  std::uint64_t bytes_written = 0;
  std::uint64_t records_lost = 0;  ///< records never written because of errors
  std::uint64_t files = 0;         ///< files written (those removed again not counted)
  std::filesystem::path current_file;
};

class spool {
 public:
  using clock = std::chrono::steady_clock;

  /// Create the directory if needed. Throws std::runtime_error when it cannot be used.
  spool(std::filesystem::path directory, std::uint64_t rotate_bytes, std::chrono::seconds rotate_interval,
        std::string name_prefix);
  spool(const spool&) = delete;
  spool& operator=(const spool&) = delete;
  ~spool();

  /// Append one session record (the same bytes the clients get). Never blocks on anything but
  /// the buffer; call flush() at the flush interval.
  void append(const logged_record& r, clock::time_point now);
  /// Write the buffer to the file (a write(2); the kernel has it even if the daemon is killed).
  void flush();
  /// Flush, fdatasync, close the file. Further appends are ignored.
  void close();

  /// Read retained-on-disk records from `seq` on, at most about `max_bytes` (at least one record
  /// when available) into `out` (raw record bytes, back to back). Returns the seq after the last
  /// record read, or `seq` when the spool does not hold it.
  std::uint64_t read(std::uint64_t seq, std::uint64_t max_bytes, std::vector<std::uint8_t>& out);
  /// True when `seq` can be read from the spool.
  [[nodiscard]] bool holds(std::uint64_t seq) const;

  [[nodiscard]] const spool_status& status() const noexcept { return status_; }

 private:
  struct file_index {
    std::filesystem::path path;
    int fd = -1;                       // open for reading (and writing while current)
    std::uint64_t first_seq = 0;       // seq of offsets[0]
    std::vector<std::uint64_t> offsets;  // file offset of each consecutive record
    std::vector<std::uint32_t> sizes;
    std::uint64_t flushed = 0;         // bytes of the file on disk
    std::uint64_t head_bytes = 0;      // file header, DESCRIPTOR (and SKIP): what every file starts with
    std::size_t head_records = 0;      // of offsets, those in the head (the session's DESCRIPTOR)
  };
  void open_new(const logged_record& sync_record, clock::time_point now);
  void fail(int err);
  void write_buffer();

  std::filesystem::path dir_;
  std::uint64_t rotate_bytes_;
  std::chrono::seconds rotate_interval_;
  std::string prefix_;
  std::vector<file_index> files_;
  bool open_ = false;                  // files_.back() is being written
  bool closed_ = false;
  clock::time_point opened_at_{};
  std::uint64_t file_size_ = 0;        // of the current file, buffered bytes included
  std::vector<std::uint8_t> buffer_;
  shared_bytes descriptor_;            // the DESCRIPTOR in force, for each new file
  std::uint64_t descriptor_seq_ = 0;
  spool_status status_;
};

}  // namespace knotstream::daemon
