#pragma once
/// \file
/// Decoding a session's records back to samples and checking them against the source recording:
/// for the tests of the session pipeline, the daemon's server and the fault suite. Header-only;
/// a test that includes it links knotstream::codec and knotstream::protocol.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/session_validator.hpp"

namespace knotstream::test {

struct decoded_session {
  std::optional<codec::knot_decoder> decoder;
  std::uint64_t first_frame = 0;
  std::size_t knots_records = 0;
  std::size_t gaps = 0;
  std::size_t drops = 0;
  std::size_t syncs = 0;
  bool ended = false;
  std::optional<protocol::end> end;
  std::string error;
  /// The DESCRIPTOR's channel table (empty: every channel a marker in mm).
  std::vector<protocol::channel_info> channels;
  double error_bound_mm = 0;

  /// Channel m at codec frame f in the channel's own unit (the codec's value × 2^-scale_exponent,
  /// as session::sample_decoder gives it).
  [[nodiscard]] std::optional<vec3> sample(std::size_t m, std::int64_t f) const {
    auto s = decoder->sample(m, f);
    if (s && m < channels.size() && channels[m].scale_exponent != 0) {
      const double k = std::ldexp(1.0, -channels[m].scale_exponent);
      s = vec3{s->x * k, s->y * k, s->z * k};
    }
    return s;
  }
  /// Channel m's bound in its own unit.
  [[nodiscard]] double bound(std::size_t m) const {
    return m < channels.size() ? channels[m].error_bound : error_bound_mm;
  }
};

/// `a` is `b`, or a version 2 file's bare SYNC of `b` (docs/protocol.md §9.3: the same seq,
/// epoch and frame, its state left out), whichever of the two was read from a file.
inline bool same_record_or_bare(const protocol::record& a, const protocol::record& b) {
  const auto* x = std::get_if<protocol::sync>(&a.body);
  const auto* y = std::get_if<protocol::sync>(&b.body);
  if (x != nullptr && y != nullptr && (x->state.empty() || y->state.empty())) {
    return a.flags == b.flags && x->seq == y->seq && x->epoch == y->epoch && x->frame == y->frame;
  }
  return a == b;
}

/// Validate (docs/protocol.md §6) and decode records in order: from the DESCRIPTOR (a session's
/// start), or after a SKIP from the next SYNC with a state.
inline decoded_session decode_session(const std::vector<protocol::record>& records) {
  decoded_session d;
  protocol::session_validator v;
  bool synced = false;
  for (const auto& r : records) {
    if (auto ok = v.check(r.body); !ok) {
      d.error = "validator: " + ok.err().message;
      return d;
    }
    if (const auto* desc = std::get_if<protocol::descriptor>(&r.body)) {
      if (!d.decoder) {
        auto dec = codec::knot_decoder::create(desc->codec_descriptor);
        if (!dec) {
          d.error = "descriptor: " + dec.err().message;
          return d;
        }
        d.decoder.emplace(std::move(*dec));
        d.first_frame = desc->first_frame;
        d.channels = desc->channels;
        d.error_bound_mm = desc->error_bound_mm;
        // A fresh decoder matches a fresh encoder: in step from the session's start.
        synced = true;
      }
    } else if (std::holds_alternative<protocol::skip>(r.body)) {
      synced = false;  // records are missing: wait for a SYNC with a state
    } else if (const auto* s = std::get_if<protocol::sync>(&r.body)) {
      d.syncs += 1;
      if (!d.decoder) continue;
      // A bare SYNC (a version 2 file: docs/protocol.md §9.3) changes nothing for a decoder in
      // step and cannot start one that is not.
      if (s->state.empty()) continue;
      if (auto ok = d.decoder->apply_sync(s->state); !ok) {
        d.error = "sync: " + ok.err().message;
        return d;
      }
      synced = true;
    } else if (const auto* k = std::get_if<protocol::knots>(&r.body)) {
      d.knots_records += 1;
      if (!d.decoder || !synced) continue;
      if (auto ok = d.decoder->decode_batch(k->payload); !ok) {
        d.error = "batch: " + ok.err().message;
        return d;
      }
    } else if (std::holds_alternative<protocol::gap>(r.body)) {
      d.gaps += 1;
    } else if (std::holds_alternative<protocol::drop>(r.body)) {
      d.drops += 1;
    } else if (const auto* e = std::get_if<protocol::end>(&r.body)) {
      d.ended = true;
      d.end = *e;
    }
  }
  return d;
}

/// Every frame of `t` from `from_frame` on: valid samples within `bound_mm`, missing where the
/// source is missing. Returns the number of samples compared.
inline std::size_t expect_matches(const decoded_session& d, const trajectory& t, double bound_mm,
                                  std::size_t from_frame = 0) {
  EXPECT_TRUE(d.error.empty()) << d.error;
  if (!d.decoder) {
    ADD_FAILURE() << "no DESCRIPTOR";
    return 0;
  }
  std::size_t compared = 0, bad = 0, validity = 0;
  double worst = 0;
  for (std::size_t f = from_frame; f < t.frames; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) {
      const auto s = d.sample(m, static_cast<std::int64_t>(f));
      if (t.is_valid(f, m)) {
        if (!s) {
          ++validity;
          continue;
        }
        const double e = distance(*s, t.at(f, m));
        worst = std::max(worst, e);
        // A model output against its own bound (the channel table), a marker against bound_mm.
        const double b = m < d.channels.size() && is_model_output(d.channels[m].kind) ? d.channels[m].error_bound : bound_mm;
        if (e > b * (1 + 1e-9)) ++bad;
        ++compared;
      } else if (s) {
        ++validity;
      }
    }
  }
  EXPECT_EQ(bad, 0u) << "samples beyond the bound; worst " << worst << " mm";
  EXPECT_EQ(validity, 0u) << "samples whose validity differs from the source";
  return compared;
}

}  // namespace knotstream::test
