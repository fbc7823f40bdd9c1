#pragma once
/// \file
/// The stream codec's curve: a piecewise cubic Hermite spline over frame time. This header holds
/// the one evaluation routine that the decoder uses and that the encoder runs to prove the error
/// bound, so both round identically (IEEE-754 double, no fused multiply-add: the project builds
/// with -ffp-contract=off, and this code uses only +, -, *, / and no library calls).

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// One knot of the stream spline: an integer frame index, a position and a tangent, both already
/// on the descriptor's grids (the values the decoder reconstructs).
struct hermite_knot {
  std::int64_t frame = 0;     ///< frame index (0-based from the descriptor's first frame)
  vec3 position_mm;           ///< dequantised position, mm
  vec3 tangent_mm_per_frame;  ///< dequantised tangent (derivative along frame time), mm/frame
};

/// One axis of the segment: h00·P₀ + h10·V₀ + h01·P₁ + h11·V₁, summed in this order.
inline double hermite_axis(double h00, double h10, double h01, double h11, double p0, double m0, double p1,
                           double m1) {
  return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
}

/// The segment a→b from its four basis values (h00, h10, h01, h11 at some s, the tangent ones
/// already scaled by the segment length): hermite_axis per axis.
inline vec3 hermite_combine(const hermite_knot& a, const hermite_knot& b, double h00, double h10, double h01,
                            double h11) {
  auto axis = [&](double p0, double m0, double p1, double m1) { return hermite_axis(h00, h10, h01, h11, p0, m0, p1, m1); };
  return {axis(a.position_mm.x, a.tangent_mm_per_frame.x, b.position_mm.x, b.tangent_mm_per_frame.x),
          axis(a.position_mm.y, a.tangent_mm_per_frame.y, b.position_mm.y, b.tangent_mm_per_frame.y),
          axis(a.position_mm.z, a.tangent_mm_per_frame.z, b.position_mm.z, b.tangent_mm_per_frame.z)};
}

/// The four basis values of a segment of `dt` frames at `offset` frames from its start
/// (s = offset / dt), the tangent ones scaled by dt. hermite_eval's arithmetic: a table of these
/// (the decoder's and the encoder's, per integer offset) gives the same bits as hermite_eval.
struct hermite_basis {
  double h00, h10, h01, h11;  ///< weights of P₀, V₀, P₁, V₁
};
/// hermite_basis at `offset` on a segment of `dt` frames.
inline hermite_basis hermite_basis_at(double offset, double dt) {
  const double s = offset / dt;
  const double s2 = s * s;
  const double s3 = s2 * s;
  return {2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * dt, 3.0 * s2 - 2.0 * s3, (s3 - s2) * dt};
}

/// hermite_basis_at at every integer offset of segments up to `max_length` frames, one row per
/// length: a decoder evaluating many segments of the same lengths looks the basis up instead of
/// dividing and multiplying it out per sample (the same bits by construction). A row of length d
/// takes 32·d bytes; `max_length` bounds the whole table. Built on first use (row), or all at
/// construction (`build_all`), after which the table is only read (built_row) and may be shared
/// between threads.
class hermite_basis_rows {
 public:
  explicit hermite_basis_rows(std::int64_t max_length, bool build_all = false) : max_(max_length) {
    if (build_all)
      for (std::int64_t d = 1; d <= max_; ++d) (void)row(d);
  }
  /// The basis at offsets 0 … dt − 1 of a dt-frame segment, built if need be, or nullptr when dt
  /// is not in [1, max_length]. Valid as long as the table: a row, once built, never moves.
  [[nodiscard]] const hermite_basis* row(std::int64_t dt) {
    if (const hermite_basis* r = built_row(dt)) return r;
    return build(dt);
  }
  /// The row if it is built, else nullptr.
  [[nodiscard]] const hermite_basis* built_row(std::int64_t dt) const {
    // Row 0 is never built, so dt < 1 (as an unsigned, huge) fails the size test or this one.
    if (std::size_t(dt) >= rows_.size() || rows_[std::size_t(dt)].empty()) return nullptr;
    return rows_[std::size_t(dt)].data();
  }

 private:
  [[gnu::noinline]] const hermite_basis* build(std::int64_t dt) {
    if (dt < 1 || dt > max_) return nullptr;
    if (rows_.size() <= std::size_t(dt)) rows_.resize(std::size_t(dt) + 1);
    auto& r = rows_[std::size_t(dt)];
    r.reserve(std::size_t(dt));
    for (std::int64_t o = 0; o < dt; ++o) r.push_back(hermite_basis_at(double(o), double(dt)));
    return r.data();
  }

  std::int64_t max_;
  std::vector<std::vector<hermite_basis>> rows_;
};

/// Frames f0 … f1 − 1 of the segment a→b (a.frame <= f0, f1 <= b.frame) from its basis row,
/// written at pos[f · stride] with valid[f · stride] = 1: hermite_combine's bits. With SSE2, x and y
/// share a register, each lane doing hermite_axis's products and sums in its order (no FMA), and
/// the knots stay in registers over the segment.
inline void hermite_fill_segment(const hermite_knot& a, const hermite_knot& b, const hermite_basis* row,
                                 std::int64_t f0, std::int64_t f1, vec3* pos, std::uint8_t* valid,
                                 std::size_t stride) {
  const hermite_basis* h = row + (f0 - a.frame);
  vec3* out = pos + std::size_t(f0) * stride;
  std::uint8_t* ok = valid + std::size_t(f0) * stride;
#if defined(__SSE2__)
  const __m128d p0 = _mm_set_pd(a.position_mm.y, a.position_mm.x);
  const __m128d m0 = _mm_set_pd(a.tangent_mm_per_frame.y, a.tangent_mm_per_frame.x);
  const __m128d p1 = _mm_set_pd(b.position_mm.y, b.position_mm.x);
  const __m128d m1 = _mm_set_pd(b.tangent_mm_per_frame.y, b.tangent_mm_per_frame.x);
  for (std::int64_t f = f0; f < f1; ++f, ++h, out += stride, ok += stride) {
    const __m128d xy = _mm_add_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_set1_pd(h->h00), p0),
                                                        _mm_mul_pd(_mm_set1_pd(h->h10), m0)),
                                             _mm_mul_pd(_mm_set1_pd(h->h01), p1)),
                                  _mm_mul_pd(_mm_set1_pd(h->h11), m1));
    _mm_storel_pd(&out->x, xy);
    _mm_storeh_pd(&out->y, xy);
    out->z = hermite_axis(h->h00, h->h10, h->h01, h->h11, a.position_mm.z, a.tangent_mm_per_frame.z,
                          b.position_mm.z, b.tangent_mm_per_frame.z);
    *ok = 1;
  }
#else
  for (std::int64_t f = f0; f < f1; ++f, ++h, out += stride, ok += stride) {
    *out = hermite_combine(a, b, h->h00, h->h10, h->h01, h->h11);
    *ok = 1;
  }
#endif
}

/// Position on the segment a→b at s = offset / (b.frame - a.frame), 0 <= s <= 1.
/// Pure, deterministic; `offset` is frame time minus a.frame (exact for integer frames).
inline vec3 hermite_eval(const hermite_knot& a, const hermite_knot& b, double offset) {
  const hermite_basis h = hermite_basis_at(offset, double(b.frame - a.frame));
  return hermite_combine(a, b, h.h00, h.h10, h.h01, h.h11);
}

}  // namespace knotstream::codec
