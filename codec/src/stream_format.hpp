#pragma once
// The stream codec's bitstream grammar, shared by encoder and decoder (one template per syntax
// element, direction chosen by the range coder type). Layout described in docs/codec-format.md.

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "knotstream/codec/descriptor.hpp"
#include "knotstream/codec/hermite.hpp"
#include "range_coder.hpp"

namespace knotstream::codec::detail {

// Encoder input range in grid steps: beyond it the rounding error of int × step could exceed the
// slack between the step and 2·bound/√3, so a one-frame segment would no longer always fit.
inline constexpr std::int64_t k_max_position_units = std::int64_t(1) << 44;
inline constexpr std::int64_t k_max_tangent_units = std::int64_t(1) << 36;   // encoder clamp
inline constexpr std::int64_t k_decoder_position_limit = std::int64_t(1) << 52;
inline constexpr std::int64_t k_decoder_tangent_limit = std::int64_t(1) << 40;
inline constexpr std::int64_t k_max_residual = std::int64_t(1) << 61;
inline constexpr std::int64_t k_max_dt = std::int64_t(1) << 20;
inline constexpr unsigned k_activity_classes = 8;
/// Classes of a knot's position residual on an axis, the context of its tangent residual there
/// (version 2): zero, then by sign and size |r| = 1, 2..3, >= 4 (tangent_context).
inline constexpr unsigned k_tangent_contexts = 7;

/// What differs between the layout versions the grammar codes.
struct grammar_options {
  bool residual_context = true;  ///< version >= 2: tangent residual models chosen by the position residual
  bool dense_step = true;        ///< version >= 3: a knot right after a one-frame step codes its own step
  static grammar_options of(std::uint8_t version) { return {version >= 2, version >= 3}; }
};

/// Event kinds within a channel's batch record.
enum class event_kind : std::uint8_t { start = 0, knot = 1, end = 2 };

struct event {
  event_kind kind = event_kind::knot;
  std::int64_t frame = 0;
  std::array<std::int64_t, 3> p{};
  std::array<std::int64_t, 3> v{};
};

/// What encoder and decoder both know about a channel after the last committed event.
struct channel_state {
  bool in_run = false;
  bool has_last = false;      // p holds the last knot of some earlier run (run-start prediction)
  std::int64_t last_frame = -1;
  std::array<std::int64_t, 3> p{};
  std::array<std::int64_t, 3> v{};
  std::uint8_t act_p = 0, act_v = 0;     // activity classes (context selection)
  // Version 3: a slow running mean of the knot positions (anchor_step), the other prediction of a
  // knot after a one-frame step. Set to p at a run start and at every batch that resets the models.
  std::array<std::int64_t, 3> anchor{};
};

/// Version 3: the anchor moves 1/2^k of the way to each knot (an arithmetic shift, so the same on
/// every machine).
inline constexpr unsigned k_anchor_shift = 3;
inline void follow_anchor(channel_state& st) {
  for (int a = 0; a < 3; ++a) st.anchor[a] += (st.p[a] - st.anchor[a]) >> k_anchor_shift;
}

/// Adaptive models; reset to this initial state at every sync point.
struct models {
  std::array<std::array<bit_model, 2>, 2> has_event{};  // [in_run][not first event]
  bit_model is_end{};
  std::array<uint_model, 2> knot_back{};  // [not first event of the channel in this batch]
  uint_model knot_step{};  // version 3: frames after the channel's last knot − 1, after a one-frame step
  bit_model anchored{};    // version 3: a knot after a one-frame step is predicted by the anchor
  // Version 3: has_event in a run [batch's last frame − the last knot's: 0, 1, more][not first event]
  std::array<std::array<bit_model, 2>, 3> has_event_near{};
  uint_model back{};
  std::array<std::array<int_model, 3>, k_activity_classes> pos{};  // [activity][axis]
  std::array<std::array<int_model, 3>, k_activity_classes> tan{};  // version 1
  // Version 2: zero flags and sign by the tangent context, magnitude by its size class.
  std::array<std::array<std::array<int_flags_model, k_tangent_contexts>, 3>, k_activity_classes> tan_flags{};
  std::array<std::array<std::array<uint_model, 3>, 3>, k_activity_classes> tan_magnitude{};
  std::array<int_model, 3> start_pos{};
  std::array<int_model, 3> start_abs{};
  std::array<int_model, 3> start_tan{};
};

/// |x|, saturated: INT64_MIN (a hostile varint can decode to it) maps to INT64_MAX instead of
/// overflowing, so every range check that uses it stays defined. Branch-free: a residual's sign is
/// a coin toss for the branch predictor.
inline std::int64_t abs64(std::int64_t x) {
  const auto s = std::uint64_t(x >> 63);
  const std::uint64_t a = (std::uint64_t(x) ^ s) - s;
  const auto top = std::uint64_t(std::numeric_limits<std::int64_t>::max());
  return std::int64_t(a < top ? a : top);
}

/// Round-half-away-from-zero of a / d, d > 0.
inline std::int64_t div_round(std::int64_t a, std::int64_t d) {
  return a >= 0 ? (a + d / 2) / d : -((-a + d / 2) / d);
}

/// div_round by a divisor fixed for the stream (the tangent divisor, 1..65536), by multiplying
/// with ceil(2^64 / d) where that is exact: for n = |a| + d/2 < 2^48 the product's error is below
/// n / 2^64 < 1/d, less than the distance from n/d to the next integer, so the floor is right.
class round_divider {
  __extension__ using u128 = unsigned __int128;  // GCC and Clang, x86-64 and ARM64

 public:
  explicit round_divider(std::int64_t d)
      : d_(d), magic_(d > 1 ? ~std::uint64_t(0) / std::uint64_t(d) + 1 : 0) {}
  [[gnu::always_inline]] std::int64_t operator()(std::int64_t a) const {
    if (d_ == 1) return a;
    const std::uint64_t n = std::uint64_t(abs64(a)) + std::uint64_t(d_ / 2);
    if (n >= (std::uint64_t(1) << 48)) [[unlikely]] return div_round(a, d_);
    const auto q = std::int64_t(u128(n) * magic_ >> 64);
    return a >= 0 ? q : -q;
  }

 private:
  std::int64_t d_;
  std::uint64_t magic_;
};

/// The knot the decoder reconstructs from grid values.
inline hermite_knot dequantise(std::int64_t frame, const std::array<std::int64_t, 3>& p,
                               const std::array<std::int64_t, 3>& v, double qp, double qv) {
  return {frame,
          {double(p[0]) * qp, double(p[1]) * qp, double(p[2]) * qp},
          {double(v[0]) * qv, double(v[1]) * qv, double(v[2]) * qv}};
}

/// Predicted end-knot grid values of a segment of `dt` frames from the channel state.
inline void predict(const channel_state& st, std::int64_t dt, const round_divider& divisor,
                    std::array<std::int64_t, 3>& p, std::array<std::int64_t, 3>& v) {
  // Linear: the last knot's tangent carried over dt. Measured better than extrapolating the
  // acceleration from the last two tangents (docs/notes/codec-measurements.md).
  for (int a = 0; a < 3; ++a) {
    v[a] = st.v[a];
    p[a] = st.p[a] + divisor(st.v[a] * dt);
  }
}

/// Context of a tangent residual from the same knot's position residual on that axis (version 2):
/// the segment's end position and end tangent err together (an acceleration the linear prediction
/// missed moves both), so the sign and size of the one tell the other's.
inline unsigned tangent_context(std::int64_t position_residual) {
  if (position_residual == 0) return 0;
  const std::int64_t q = abs64(position_residual);
  const unsigned size = q < 2 ? 0u : q < 4 ? 1u : 2u;
  return 1u + 2u * size + (position_residual < 0 ? 1u : 0u);
}
/// The size alone (0: |r| <= 1, 1: 2..3, 2: >= 4): the tangent magnitude's context (version 2).
inline unsigned tangent_size_class(unsigned context) { return context == 0 ? 0u : (context - 1) / 2; }

/// Activity class of a channel from its last residuals: the bit length of their sum, capped.
inline std::uint8_t activity(const std::array<std::int64_t, 3>& r) {
  const std::uint64_t sum = std::uint64_t(abs64(r[0])) + std::uint64_t(abs64(r[1])) + std::uint64_t(abs64(r[2]));
  const unsigned bits = sum == 0 ? 0u : unsigned(64 - __builtin_clzll(sum));
  return std::uint8_t(bits < k_activity_classes - 1 ? bits : k_activity_classes - 1);
}

// The grammar of one channel's events of a batch (code_channel below). Always inlined into
// code_channel: a separate function would take the decoder's local copy by reference and keep its
// state in memory.
template <class RC>
[[gnu::always_inline]] inline bool code_channel_body(RC& rc, models& m, grammar_options g, channel_state& st,
                                                     std::int64_t batch_first, std::int64_t batch_last,
                                                     const round_divider& divisor, std::vector<event>& evs,
                                                     std::size_t max_events) {
  std::size_t i = 0;
  bool prev_dense = false;
  for (;; ++i) {
    unsigned has = RC::encoding ? unsigned(i < evs.size()) : 0u;
    // Version 3, in a run: the model also by how far the last knot is from the batch's last frame
    // (0, 1, more): after a knot at the last frame only a run end can follow, and the encoder
    // leaves a channel's newest samples for the next batch.
    bit_model& hm = !(g.dense_step && st.in_run)
                        ? m.has_event[st.in_run ? 1 : 0][i == 0 ? 0 : 1]
                        : m.has_event_near[std::size_t(std::clamp<std::int64_t>(batch_last - st.last_frame, 0, 2))][i == 0 ? 0 : 1];
    rc.bit(hm, has);
    if (!has) return true;
    if constexpr (!RC::encoding) {
      if (i >= max_events) return false;
      evs.emplace_back();
    }
    event& e = evs[i];
    if (!st.in_run) {
      e.kind = event_kind::start;
      std::uint64_t back = RC::encoding ? std::uint64_t(batch_last - e.frame) : 0;
      code_uint(rc, m.back, back);
      if constexpr (!RC::encoding) {
        if (back > std::uint64_t(k_max_dt) + std::uint64_t(batch_last - batch_first)) return false;
        e.frame = batch_last - std::int64_t(back);
        if (st.has_last && e.frame <= st.last_frame + 1) return false;  // a gap separates runs
        if (e.frame < 0) return false;
      }
      unsigned prev_zero = 2;
      for (int a = 0; a < 3; ++a) {
        const std::int64_t base = st.has_last ? st.p[a] : 0;
        std::int64_t r = RC::encoding ? e.p[a] - base : 0;
        code_int(rc, st.has_last ? m.start_pos[a] : m.start_abs[a], prev_zero, r);
        if constexpr (!RC::encoding) {
          if (abs64(r) > k_max_residual) return false;
          e.p[a] = base + r;
          if (abs64(e.p[a]) > k_decoder_position_limit) return false;
        }
        prev_zero = r == 0 ? 1u : 0u;
      }
      prev_zero = 2;
      for (int a = 0; a < 3; ++a) {
        std::int64_t r = RC::encoding ? e.v[a] : 0;
        code_int(rc, m.start_tan[a], prev_zero, r);
        if constexpr (!RC::encoding) {
          if (abs64(r) > k_decoder_tangent_limit) return false;
          e.v[a] = r;
        }
        prev_zero = r == 0 ? 1u : 0u;
      }
      st.in_run = true;
      st.has_last = true;
      st.last_frame = e.frame;
      st.p = e.p;
      st.v = e.v;
      st.anchor = e.p;
      prev_dense = false;
      continue;
    }
    unsigned is_end = RC::encoding ? unsigned(e.kind == event_kind::end) : 0u;
    rc.bit(m.is_end, is_end);
    if (is_end) {
      e.kind = event_kind::end;
      e.frame = st.last_frame;
      st.in_run = false;
      prev_dense = false;
      continue;
    }
    e.kind = event_kind::knot;
    // Knot time. Version 3, when the channel's previous event in this batch was a knot one frame
    // after its predecessor (where the motion is not modelled, every knot is one): the step from the last knot, − 1, which is then
    // nearly always 0. Otherwise its distance back from the batch's last frame: knots cluster at the
    // batch end.
    if (g.dense_step && prev_dense) {
      std::uint64_t step = RC::encoding ? std::uint64_t(e.frame - st.last_frame - 1) : 0;
      code_uint(rc, m.knot_step, step);
      if constexpr (!RC::encoding) {
        if (step >= std::uint64_t(batch_last - st.last_frame) || step >= std::uint64_t(k_max_dt)) return false;
        e.frame = st.last_frame + 1 + std::int64_t(step);
      }
    } else {
      std::uint64_t back = RC::encoding ? std::uint64_t(batch_last - e.frame) : 0;
      code_uint(rc, m.knot_back[i == 0 ? 0 : 1], back);
      if constexpr (!RC::encoding) {
        if (back > std::uint64_t(k_max_dt)) return false;
        e.frame = batch_last - std::int64_t(back);
        if (e.frame <= st.last_frame || e.frame - st.last_frame > k_max_dt) return false;
      }
    }
    const std::int64_t dt = e.frame - st.last_frame;
    std::array<std::int64_t, 3> pp{}, pv{};
    predict(st, dt, divisor, pp, pv);
    // Version 3, a knot one frame after the last: the bit `anchored` chooses the anchor as the
    // position's prediction (noise around a place: a running mean predicts it better than the
    // last knot, whose noise the prediction would add). The encoder takes it when the residuals'
    // bit lengths sum shorter.
    if (g.dense_step && dt == 1) {
      unsigned anchored = 0;
      if constexpr (RC::encoding) {
        int lin = 0, anc = 0;
        for (int a = 0; a < 3; ++a) {
          lin += 64 - __builtin_clzll(std::uint64_t(abs64(e.p[a] - pp[a])) | 1);
          anc += 64 - __builtin_clzll(std::uint64_t(abs64(e.p[a] - st.anchor[a])) | 1);
        }
        anchored = unsigned(anc < lin);
      }
      rc.bit(m.anchored, anchored);
      if (anchored) pp = st.anchor;
    }
    prev_dense = dt == 1;
    // Tried and measured worse: predicting these residuals from the previous channel's at the same
    // knot (53.0x against 55.4x at 0.5 cm), or using them as context (55.0x); docs/notes/codec-measurements.md.
    unsigned prev_zero = 2;
    std::array<std::int64_t, 3> rp{}, rv{};
    for (int a = 0; a < 3; ++a) {
      std::int64_t r = RC::encoding ? e.p[a] - pp[a] : 0;
      code_int(rc, m.pos[st.act_p][a], prev_zero, r);
      rp[a] = r;
      if constexpr (!RC::encoding) {
        if (abs64(r) > k_max_residual) return false;
        e.p[a] = pp[a] + r;
        if (abs64(e.p[a]) > k_decoder_position_limit) return false;
      }
      prev_zero = r == 0 ? 1u : 0u;
    }
    prev_zero = 2;
    for (int a = 0; a < 3; ++a) {
      std::int64_t r = RC::encoding ? e.v[a] - pv[a] : 0;
      // One coding call for both versions (two inlined copies measured slower); the models by version.
      const unsigned tc = tangent_context(rp[a]);
      auto& t = m.tan[st.act_v][a];
      auto& f = m.tan_flags[st.act_v][a][tc];
      const bool v2 = g.residual_context;
      code_int(rc, v2 ? f.zero : t.zero, v2 ? f.sign : t.sign,
               v2 ? m.tan_magnitude[st.act_v][a][tangent_size_class(tc)] : t.magnitude, prev_zero, r);
      rv[a] = r;
      if constexpr (!RC::encoding) {
        if (abs64(r) > k_max_residual) return false;
        e.v[a] = pv[a] + r;
        if (abs64(e.v[a]) > k_decoder_tangent_limit) return false;
      }
      prev_zero = r == 0 ? 1u : 0u;
    }
    st.last_frame = e.frame;
    st.p = e.p;
    st.v = e.v;
    st.act_p = activity(rp);
    st.act_v = activity(rv);
    if (g.dense_step) follow_anchor(st);
  }
}

/// Code one channel's events of a batch. Decoding appends to `evs` (at most max_events) and
/// returns false on malformed input. `st` is advanced in both directions. The decoder works on a
/// local copy of the range decoder (its state stays in registers) and writes it back.
template <class RC>
bool code_channel(RC& rc, models& m, grammar_options g, channel_state& st, std::int64_t batch_first,
                  std::int64_t batch_last, const round_divider& divisor, std::vector<event>& evs,
                  std::size_t max_events) {
  if constexpr (RC::encoding) {
    return code_channel_body(rc, m, g, st, batch_first, batch_last, divisor, evs, max_events);
  } else {
    RC local = rc;
    const bool ok = code_channel_body(local, m, g, st, batch_first, batch_last, divisor, evs, max_events);
    rc = local;
    return ok;
  }
}

/// Sync-point body: plain varints (see docs/codec-format.md).
inline void write_channel_state(std::vector<std::uint8_t>& out, const channel_state& st,
                                std::int64_t next_frame) {
  const unsigned flags = (st.in_run ? 1u : 0u) | (st.has_last ? 2u : 0u);
  out.push_back(std::uint8_t(flags));
  if (!st.has_last) return;
  out.push_back(std::uint8_t(st.act_p | (st.act_v << 4)));
  put_varint(out, std::uint64_t(next_frame - st.last_frame));
  for (int a = 0; a < 3; ++a) put_varint(out, zigzag(st.p[a]));
  for (int a = 0; a < 3; ++a) put_varint(out, zigzag(st.v[a]));
}

}  // namespace knotstream::codec::detail
