#include "knotstream/protocol/session_validator.hpp"

#include <type_traits>

namespace knotstream::protocol {

result<void> session_validator::check(const message& m) {
  // Work on a copy and commit only on success, so a rejected record changes nothing.
  session_validator next = *this;

  if (const auto* s = std::get_if<skip>(&m)) {
    if (next.last_seq_) {
      const std::uint64_t expected = next.pending_skip_end_ ? *next.pending_skip_end_ : *next.last_seq_ + 1;
      if (s->seq_begin != expected) return make_error("SKIP does not start at the next expected sequence number");
    } else if (next.pending_skip_end_ && s->seq_begin != *next.pending_skip_end_) {
      return make_error("SKIP does not continue the previous SKIP");
    }
    next.pending_skip_end_ = s->seq_end;
    *this = std::move(next);
    return {};
  }

  const auto seq = session_seq(m);
  if (!seq) return {};  // connection records carry no session state

  if (const auto* d = std::get_if<descriptor>(&m)) {
    if (!next.session_ || *next.session_ != d->session) {
      // A new session: every expectation restarts (spec §6.2).
      next = session_validator{};
      next.session_ = d->session;
    } else if (next.epoch_ && d->epoch < *next.epoch_) {
      return make_error("DESCRIPTOR epoch goes back");
    }
  }

  if (next.ended_) return make_error("session record after END");
  if (next.last_seq_) {
    if (*seq <= *next.last_seq_) return make_error("sequence number does not increase");
    if (*seq != *next.last_seq_ + 1 && (!next.pending_skip_end_ || *next.pending_skip_end_ != *seq))
      return make_error("sequence number skips records without a SKIP");
  } else if (next.pending_skip_end_ && *next.pending_skip_end_ != *seq) {
    return make_error("first sequence number after a SKIP is not the SKIP's end");
  }

  const auto require_epoch = [&next](std::uint32_t epoch) -> result<void> {
    if (!next.epoch_) return make_error("record needs a DESCRIPTOR first");
    if (epoch != *next.epoch_) return make_error("record epoch is not the current descriptor epoch");
    return {};
  };

  if (const auto* d = std::get_if<descriptor>(&m)) {
    if (!next.epoch_ || d->epoch != *next.epoch_) next.knots_frame_end_.reset();
    next.epoch_ = d->epoch;
    next.channels_ = static_cast<std::uint16_t>(d->labels.size());
  } else if (const auto* k = std::get_if<knots>(&m)) {
    if (auto r = require_epoch(k->epoch); !r) return r;
    if (next.knots_frame_end_ && k->frame_begin < *next.knots_frame_end_)
      return make_error("KNOTS frame range goes back");
    next.knots_frame_end_ = k->frame_end;
  } else if (const auto* s = std::get_if<sync>(&m)) {
    if (auto r = require_epoch(s->epoch); !r) return r;
  } else if (const auto* g = std::get_if<gap>(&m)) {
    if (auto r = require_epoch(g->epoch); !r) return r;
    if (g->channel >= *next.channels_) return make_error("GAP channel beyond the channel count");
  } else if (std::holds_alternative<end>(m)) {
    next.ended_ = true;
  }

  next.last_seq_ = *seq;
  next.pending_skip_end_.reset();
  *this = std::move(next);
  return {};
}

}  // namespace knotstream::protocol
