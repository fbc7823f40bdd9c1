#pragma once
/// \file
/// retention_log: the session's encoded records, kept in memory for resuming and lagging clients.
///
/// The daemon encodes each session record once; every client is served from here (encoding is
/// done once per session, not per client). Pure: time arrives as an argument.

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "knotstream/session/session_record.hpp"

namespace knotstream::daemon {

// The record type is the session pipeline's (knotstream::session); the daemon names it as its own.
using session::logged_record;
using session::record_kind;
using session::shared_bytes;

/// The in-memory retention buffer: records with consecutive sequence numbers, trimmed from the
/// front by age and total size, never trimmed past the newest SYNC (so a late joiner can always
/// start) and never losing the DESCRIPTOR in force. Not thread-safe (one owner: the io_context).
class retention_log {
 public:
  /// Keep records for `retention` and at most `max_bytes` (approximately: the newest SYNC and
  /// everything after it are kept even beyond the byte budget).
  retention_log(std::chrono::steady_clock::duration retention, std::uint64_t max_bytes);

  /// Append the next record. Its seq must be next_seq() (asserted: the daemon numbers records).
  void append(logged_record r, std::chrono::steady_clock::time_point now);

  /// Drop records older than the retention or beyond the byte budget.
  void trim(std::chrono::steady_clock::time_point now);

  /// Oldest retained sequence number (== next_seq() when empty).
  [[nodiscard]] std::uint64_t first_seq() const noexcept { return first_seq_; }
  /// Sequence number the next appended record gets.
  [[nodiscard]] std::uint64_t next_seq() const noexcept { return first_seq_ + records_.size(); }
  /// The record with this seq, or nullptr when it is not (or no longer) retained.
  [[nodiscard]] const logged_record* find(std::uint64_t seq) const noexcept;
  /// Sequence number of the newest SYNC at or before `seq`, if retained.
  [[nodiscard]] std::optional<std::uint64_t> sync_at_or_before(std::uint64_t seq) const noexcept;
  /// Sequence number of the oldest retained SYNC, if any.
  [[nodiscard]] std::optional<std::uint64_t> oldest_sync() const noexcept;
  /// Sequence number of the newest SYNC, if any is retained.
  [[nodiscard]] std::optional<std::uint64_t> latest_sync() const noexcept;
  /// The DESCRIPTOR in force (the newest appended), even after it was trimmed from the log.
  [[nodiscard]] const logged_record* current_descriptor() const noexcept;
  /// Bytes held by retained records.
  [[nodiscard]] std::uint64_t bytes() const noexcept { return bytes_; }
  /// Bytes from `seq` (inclusive) to the end of the log; O(1).
  [[nodiscard]] std::uint64_t bytes_from(std::uint64_t seq) const noexcept;

 private:
  std::chrono::steady_clock::duration retention_;
  std::uint64_t max_bytes_;
  bool started_ = false;
  std::uint64_t first_seq_ = 0;
  std::uint64_t bytes_ = 0;
  std::uint64_t appended_bytes_ = 0;
  std::deque<logged_record> records_;
  std::vector<std::uint64_t> sync_seqs_;   // ascending, retained SYNC records
  std::optional<logged_record> descriptor_;
};

}  // namespace knotstream::daemon
