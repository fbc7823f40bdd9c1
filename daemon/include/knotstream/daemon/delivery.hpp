#pragma once
/// \file
/// delivery_cursor: the per-client delivery policy. Decides, for one client, what goes next on
/// its connection: a record from the retention log, a SKIP, a read from the spool, or nothing.
/// Pure and single-threaded; the server shell asks it each time the client's socket can take
/// more, so a slow client never holds anything up but itself.

#include <cstdint>
#include <variant>

#include "knotstream/daemon/retention_log.hpp"

namespace knotstream::daemon {

/// How a client wants its data (the SUBSCRIBE delivery class).
enum class delivery_class : std::uint8_t {
  record = 1,  ///< lossless: never skipped; served from retention, then the spool
  live = 2,    ///< bounded latency: when it falls behind, older data is skipped to a SYNC
};

/// Why records were skipped (mirrors the protocol's SKIP reasons).
enum class skip_cause : std::uint8_t { live_policy = 1, expired = 2, late_join = 3 };

/// Send this retained record (resent: it is a repeat of a record sent before, e.g. the
/// DESCRIPTOR again after a skip).
struct send_record {
  const logged_record* record = nullptr;
  bool resent = false;
};
/// Tell the client that session records [seq_begin, seq_end) will not come.
struct send_skip {
  std::uint64_t seq_begin = 0;
  std::uint64_t seq_end = 0;
  skip_cause cause = skip_cause::live_policy;
};
/// A record client is behind the retention log: serve `seq` onwards from the spool (or, with no
/// spool, call expire() and SKIP what is gone).
struct read_spool {
  std::uint64_t seq = 0;
};
/// Nothing to do now: the client is up to date, or its queue is full.
struct wait {};

using delivery_action = std::variant<send_record, send_skip, read_spool, wait>;

/// Counters a cursor keeps for STATS.
struct delivery_counters {
  std::uint64_t records_sent = 0;
  std::uint64_t bytes_sent = 0;
  std::uint64_t records_skipped = 0;
  std::uint64_t skips = 0;
};

class delivery_cursor {
 public:
  /// A new subscriber: a recorder starts at the oldest retained SYNC, a live client at the
  /// newest; both get the DESCRIPTOR in force first (with its own seq), then a late-join SKIP
  /// of the records between it and the start.
  static delivery_cursor join(delivery_class cls, const retention_log& log);
  /// A resuming client that has every record up to and including `last_seq`.
  static delivery_cursor resume(delivery_class cls, std::uint64_t last_seq, const retention_log& log);

  /// Decide what comes next. `queued_bytes` is what the client's socket has not written yet;
  /// `queue_limit` the per-client bound.
  [[nodiscard]] delivery_action next(const retention_log& log, std::uint64_t queued_bytes,
                                     std::uint64_t queue_limit) const;

  /// The shell did what next() said.
  void done(const send_record& a);
  void done(const send_skip& a);
  /// The shell served records up to (excluding) `next_seq` from the spool.
  void served_from_spool(std::uint64_t next_seq, std::uint64_t bytes);
  /// No spool holds what the client missed: skip to `seq` (the shell sends the SKIP it returns).
  [[nodiscard]] send_skip expire(const retention_log& log) const;

  [[nodiscard]] std::uint64_t next_seq() const noexcept { return next_seq_; }
  [[nodiscard]] delivery_class cls() const noexcept { return cls_; }
  [[nodiscard]] const delivery_counters& counters() const noexcept { return counters_; }
  /// How far behind the log the client is, in bytes.
  [[nodiscard]] std::uint64_t lag_bytes(const retention_log& log) const noexcept {
    return log.bytes_from(next_seq_);
  }

 private:
  delivery_cursor(delivery_class cls, std::uint64_t next_seq) : cls_(cls), next_seq_(next_seq) {}

  delivery_class cls_;
  std::uint64_t next_seq_;
  std::uint64_t skip_from_ = 0;         // a pending late-join SKIP [skip_from_, next_seq_)
  bool pending_join_skip_ = false;
  bool pending_descriptor_ = false;     // send the DESCRIPTOR in force before anything else
  std::uint64_t descriptor_sent_seq_ = UINT64_MAX;
  delivery_counters counters_;
};

}  // namespace knotstream::daemon
