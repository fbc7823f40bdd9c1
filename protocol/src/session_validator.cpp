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
    if (!next.epoch_ || d->epoch != *next.epoch_) {
      next.knots_frame_end_.reset();
      next.parameters_seen_ = false;
      next.analog_setup_.reset();
      next.analog_frame_end_.reset();
    }
    next.epoch_ = d->epoch;
    next.first_frame_ = d->first_frame;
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
  } else if (std::holds_alternative<parameters>(m)) {
    if (!next.epoch_) return make_error("PARAMETERS needs a DESCRIPTOR first");
    if (next.parameters_seen_) return make_error("a second PARAMETERS in the epoch");
    next.parameters_seen_ = true;
  } else if (const auto* s = std::get_if<analog_setup>(&m)) {
    if (!next.epoch_) return make_error("ANALOG_SETUP needs a DESCRIPTOR first");
    if (next.analog_setup_) return make_error("a second ANALOG_SETUP in the epoch");
    next.analog_setup_ = analog_layout{static_cast<std::uint16_t>(s->channels.size()), s->samples_per_frame};
  } else if (const auto* a = std::get_if<analog>(&m)) {
    if (!next.analog_setup_) return make_error("ANALOG before an ANALOG_SETUP in the epoch");
    if (a->frame_begin < next.first_frame_) return make_error("ANALOG frames before the DESCRIPTOR's first frame");
    if (next.analog_frame_end_ && a->frame_begin < *next.analog_frame_end_)
      return make_error("ANALOG frames overlap or go back");
    if (a->channel_count != next.analog_setup_->channels)
      return make_error("ANALOG channel count is not the ANALOG_SETUP's");
    // Counted without overflow: channels × samples per frame fits 32 bits. (0 only for a setup
    // whose fields the caller did not validate.)
    const std::uint64_t per_frame = std::uint64_t(next.analog_setup_->channels) * next.analog_setup_->samples_per_frame;
    if (per_frame == 0 || a->stored.size() % per_frame != 0 || a->stored.size() / per_frame != a->frame_end - a->frame_begin)
      return make_error("ANALOG value count is not frames x samples per frame x channels");
    next.analog_frame_end_ = a->frame_end;
  } else if (std::holds_alternative<end>(m)) {
    next.ended_ = true;
  }

  next.last_seq_ = *seq;
  next.pending_skip_end_.reset();
  *this = std::move(next);
  return {};
}

}  // namespace knotstream::protocol
