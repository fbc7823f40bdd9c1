#include "knotstream/daemon/delivery.hpp"

namespace knotstream::daemon {

delivery_cursor delivery_cursor::join(delivery_class cls, const retention_log& log) {
  std::uint64_t start = log.first_seq();
  // A decoder can only start at a SYNC. A recorder takes the oldest one retained (as much of the
  // session as is left), a live viewer the newest (the least latency).
  if (cls == delivery_class::live) {
    if (auto s = log.latest_sync()) start = *s;
  } else if (auto s = log.oldest_sync()) {
    start = *s;
  }
  delivery_cursor c(cls, start);
  // The DESCRIPTOR in force goes first (its own seq, so a fresh decoder may start there), then a
  // late-join SKIP from just after it to the start (docs/protocol.md §6.1).
  c.pending_descriptor_ = true;
  return c;
}

delivery_cursor delivery_cursor::resume(delivery_class cls, std::uint64_t last_seq,
                                        const retention_log& log) {
  (void)log;  // the client has the DESCRIPTOR of what it already received
  return delivery_cursor(cls, last_seq + 1);
}

delivery_action delivery_cursor::next(const retention_log& log, std::uint64_t queued_bytes,
                                      std::uint64_t queue_limit) const {
  if (pending_descriptor_) {
    const auto* d = log.current_descriptor();
    if (d != nullptr && d->seq < next_seq_) return send_record{d, true};
  }
  if (pending_join_skip_) return send_skip{skip_from_, next_seq_, skip_cause::late_join};
  if (next_seq_ >= log.next_seq()) return wait{};

  if (cls_ == delivery_class::record) {
    if (next_seq_ < log.first_seq()) return read_spool{next_seq_};
    if (queued_bytes >= queue_limit) return wait{};
    return send_record{log.find(next_seq_), false};
  }

  // Live: behind the log, or more than a queue's worth behind, jumps to the newest SYNC.
  const bool expired = next_seq_ < log.first_seq();
  const bool too_far = queued_bytes + log.bytes_from(next_seq_) > queue_limit;
  if (expired || too_far) {
    if (auto s = log.latest_sync(); s && *s > next_seq_) {
      return send_skip{next_seq_, *s, expired ? skip_cause::expired : skip_cause::live_policy};
    }
    if (expired) return send_skip{next_seq_, log.first_seq(), skip_cause::expired};
  }
  if (queued_bytes >= queue_limit) return wait{};
  return send_record{log.find(next_seq_), false};
}

void delivery_cursor::done(const send_record& a) {
  counters_.records_sent += 1;
  counters_.bytes_sent += a.record->size();
  if (a.record->kind == record_kind::descriptor) {
    descriptor_sent_seq_ = a.record->seq;
    pending_descriptor_ = false;
  }
  if (a.resent) {
    // The DESCRIPTOR again, from before next_seq_: no advance; what lies between it and the
    // start is announced as skipped.
    if (a.record->seq + 1 < next_seq_) {
      pending_join_skip_ = true;
      skip_from_ = a.record->seq + 1;
    }
    return;
  }
  ++next_seq_;
}

void delivery_cursor::done(const send_skip& a) {
  if (a.cause == skip_cause::late_join && pending_join_skip_) {
    pending_join_skip_ = false;
    return;
  }
  counters_.skips += 1;
  counters_.records_skipped += a.seq_end - a.seq_begin;
  next_seq_ = a.seq_end;
  // A session has one descriptor epoch (the daemon never changes parameters mid-session), so
  // the client still has the DESCRIPTOR in force: re-sending it here would break the strictly
  // increasing sequence numbers of docs/protocol.md §6.1.
}

void delivery_cursor::served_from_spool(std::uint64_t next_seq, std::uint64_t bytes) {
  counters_.records_sent += next_seq - next_seq_;
  counters_.bytes_sent += bytes;
  next_seq_ = next_seq;
}

send_skip delivery_cursor::expire(const retention_log& log) const {
  return send_skip{next_seq_, log.oldest_sync().value_or(log.first_seq()), skip_cause::expired};
}

}  // namespace knotstream::daemon
