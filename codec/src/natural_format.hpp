#pragma once
// The offline and sync file formats (spline kinds natural_cubic_offline / natural_cubic_sync):
// payload grammar shared by encoder and decoder (one template per element, direction chosen by the
// range coder type), and the one routine that turns decoded knots into a run and evaluates it.
// Layout described in docs/codec-format.md, "Offline and sync payloads".

#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/codec/natural_spline.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "range_coder.hpp"
#include "stream_format.hpp"

namespace knotstream::codec::detail {

/// Frames one offline payload may span (memory of a decoder is bounded by it and the budget).
inline constexpr std::uint64_t k_natural_max_frames = std::uint64_t(1) << 28;
/// |grid value| a decoder accepts.
inline constexpr std::int64_t k_natural_value_limit = std::int64_t(1) << 46;
/// Knots (and key frames) one payload may carry per byte, plus a constant: a generous bound (a
/// real knot costs well over 1/64 byte) that keeps a hostile payload from exhausting memory.
inline constexpr std::size_t k_natural_knots_per_byte = 1024;
inline constexpr std::size_t k_natural_knots_base = 4096;

using grid3 = std::array<std::int64_t, 3>;

/// One run of one channel in grid units: knot frames (absolute frame indices, first = the run's
/// first frame, last = its last frame) and values.
struct natural_run {
  std::vector<std::int64_t> frames;
  std::vector<grid3> values;
};

/// Adaptive models of one payload (fresh at every payload: payloads decode independently).
struct natural_models {
  std::array<bit_model, 2> has_run{};  // [not the channel's first run]
  uint_model run_offset{};
  uint_model run_length{};
  std::array<uint_model, 8> gap{};     // [bit length of the previous knot gap, capped]
  uint_model key_count{};
  uint_model key_gap{};
  std::array<std::array<int_model, 3>, k_activity_classes> pos{};  // [activity][axis]
  std::array<int_model, 3> start_pos{};
  std::array<int_model, 3> start_abs{};
};

inline unsigned bit_class(std::uint64_t v, unsigned cap) {
  const unsigned bits = v == 0 ? 0u : unsigned(64 - __builtin_clzll(v));
  return bits < cap ? bits : cap;
}

/// Predicted grid value of knot i >= 1 of a run: linear extrapolation through the previous two
/// knots scaled by the time gaps (integer arithmetic, round half away from zero), the previous
/// knot when there is only one or when the product would leave a safe range.
inline grid3 natural_predict(const natural_run& r, std::size_t i) {
  const grid3& p1 = r.values[i - 1];
  if (i < 2) return p1;
  const grid3& p0 = r.values[i - 2];
  const std::int64_t dt = r.frames[i] - r.frames[i - 1], dt0 = r.frames[i - 1] - r.frames[i - 2];
  grid3 out = p1;
  for (std::size_t a = 0; a < 3; ++a) {
    const std::int64_t d = p1[a] - p0[a];
    if (abs64(d) < (std::int64_t(1) << 40) && dt < (std::int64_t(1) << 22)) out[a] = p1[a] + div_round(d * dt, dt0);
  }
  return out;
}

/// Code the key-frame set of a sync payload: count, then the first key and the gaps - 1.
template <class RC>
bool code_keys(RC& rc, natural_models& m, std::uint64_t frames, std::vector<std::int64_t>& keys,
               std::size_t& budget) {
  std::uint64_t count = RC::encoding ? std::uint64_t(keys.size()) : 0;
  code_uint(rc, m.key_count, count);
  if constexpr (!RC::encoding) {
    if (count > frames || count > budget) return false;
    budget -= std::size_t(count);
    keys.resize(std::size_t(count));
  }
  std::int64_t prev = -1;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    std::uint64_t g = RC::encoding ? std::uint64_t(keys[i] - prev - 1) : 0;
    code_uint(rc, m.key_gap, g);
    if constexpr (!RC::encoding) {
      if (g >= frames || std::uint64_t(prev + 1) + g >= frames) return false;
      keys[i] = prev + 1 + std::int64_t(g);
    }
    prev = keys[i];
  }
  return true;
}

/// Code one channel's runs. `keys` (sync kind only, else empty and unused) are the shared key
/// frames; a run's knots are then exactly the keys inside it, which must include its ends.
/// Decoding appends to `runs`; false on malformed input.
template <class RC>
bool code_natural_channel(RC& rc, natural_models& m, bool sync_kind, std::span<const std::int64_t> keys,
                          std::uint64_t frames, std::vector<natural_run>& runs, std::size_t& budget) {
  std::int64_t cursor = 0;
  bool has_last = false;
  grid3 last{};
  std::uint8_t act = 0;
  for (std::size_t ri = 0;; ++ri) {
    unsigned has = RC::encoding ? unsigned(ri < runs.size()) : 0u;
    rc.bit(m.has_run[ri == 0 ? 0 : 1], has);
    if (!has) return true;
    if constexpr (!RC::encoding) runs.emplace_back();
    natural_run& r = runs[ri];
    std::uint64_t off = RC::encoding ? std::uint64_t(r.frames.front() - cursor) : 0;
    std::uint64_t len1 = RC::encoding ? std::uint64_t(r.frames.back() - r.frames.front()) : 0;
    code_uint(rc, m.run_offset, off);
    code_uint(rc, m.run_length, len1);
    if constexpr (!RC::encoding) {
      if (off >= frames || std::uint64_t(cursor) + off >= frames) return false;
      const std::int64_t t0 = cursor + std::int64_t(off);
      if (len1 >= frames || std::uint64_t(t0) + len1 >= frames) return false;
      const std::int64_t t1 = t0 + std::int64_t(len1);
      if (sync_kind) {
        auto b = std::lower_bound(keys.begin(), keys.end(), t0);
        auto e = std::upper_bound(keys.begin(), keys.end(), t1);
        if (b == keys.end() || *b != t0 || *(e - 1) != t1) return false;
        if (std::size_t(e - b) > budget) return false;
        budget -= std::size_t(e - b);
        r.frames.assign(b, e);
      } else {
        if (budget == 0) return false;
        --budget;
        r.frames.push_back(t0);
      }
    }
    if (!sync_kind) {
      // Knot gaps until the run's last frame.
      std::uint64_t prev_gap = 0;
      const std::int64_t t1 = RC::encoding ? r.frames.back() : r.frames.front() + std::int64_t(len1);
      for (std::size_t i = 1;; ++i) {
        const std::int64_t f = r.frames[i - 1];
        if (f == t1) break;
        std::uint64_t g = RC::encoding ? std::uint64_t(r.frames[i] - f - 1) : 0;
        code_uint(rc, m.gap[bit_class(prev_gap, 7)], g);
        if constexpr (!RC::encoding) {
          if (g >= std::uint64_t(t1 - f)) return false;
          if (budget == 0) return false;
          --budget;
          r.frames.push_back(f + 1 + std::int64_t(g));
        }
        prev_gap = g + 1;
      }
    }
    if constexpr (!RC::encoding) r.values.resize(r.frames.size());
    for (std::size_t i = 0; i < r.frames.size(); ++i) {
      const grid3 pred = i == 0 ? (has_last ? last : grid3{}) : natural_predict(r, i);
      unsigned prev_zero = 2;
      grid3 res{};
      for (std::size_t a = 0; a < 3; ++a) {
        int_model& im = i == 0 ? (has_last ? m.start_pos[a] : m.start_abs[a]) : m.pos[act][a];
        std::int64_t v = RC::encoding ? r.values[i][a] - pred[a] : 0;
        code_int(rc, im, prev_zero, v);
        if constexpr (!RC::encoding) {
          if (abs64(v) > k_max_residual) return false;
          const std::int64_t x = pred[a] + v;
          if (abs64(x) > k_natural_value_limit) return false;
          r.values[i][a] = x;
        }
        res[a] = v;
        prev_zero = v == 0 ? 1u : 0u;
      }
      if (i > 0) act = activity(res);
    }
    has_last = true;
    last = r.values.back();
    cursor = r.frames.back() + 2;  // runs are separated by at least one missing frame
  }
}

/// The decoder's run: dequantised knots, the spline's second derivatives, and (informative) its
/// first derivative at each knot as the knot's tangent.
inline decoded_run make_natural_run(const natural_run& r, double qp) {
  decoded_run out;
  const std::size_t n = r.frames.size();
  std::vector<vec3> y(n), dp;
  std::vector<double> cp;
  for (std::size_t i = 0; i < n; ++i)
    y[i] = {double(r.values[i][0]) * qp, double(r.values[i][1]) * qp, double(r.values[i][2]) * qp};
  natural_moments(r.frames, y, out.moments_mm_per_frame2, cp, dp);
  const auto& M = out.moments_mm_per_frame2;
  out.knots.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    out.knots[i].frame = r.frames[i];
    out.knots[i].position_mm = y[i];
    if (n < 2) continue;
    const std::size_t a = i + 1 < n ? i : i - 1;
    const double h = double(r.frames[a + 1] - r.frames[a]);
    const vec3 chord = (1.0 / h) * (y[a + 1] - y[a]);
    out.knots[i].tangent_mm_per_frame = i + 1 < n ? chord - (h / 6.0) * (2.0 * M[a] + M[a + 1])
                                                  : chord + (h / 6.0) * (M[a] + 2.0 * M[a + 1]);
  }
  out.closed = true;
  return out;
}

}  // namespace knotstream::codec::detail
