#pragma once
/// \file
/// The stream codec's curve: a piecewise cubic Hermite spline over frame time. This header holds
/// the one evaluation routine that the decoder uses and that the encoder runs to prove the error
/// bound, so both round identically (IEEE-754 double, no fused multiply-add: the project builds
/// with -ffp-contract=off, and this code uses only +, -, *, / and no library calls).

#include <cstdint>

#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// One knot of the stream spline: an integer frame index, a position and a tangent, both already
/// on the descriptor's grids (the values the decoder reconstructs).
struct hermite_knot {
  std::int64_t frame = 0;     ///< frame index (0-based from the descriptor's first frame)
  vec3 position_mm;           ///< dequantised position, mm
  vec3 tangent_mm_per_frame;  ///< dequantised tangent (derivative along frame time), mm/frame
};

/// The segment a→b from its four basis values (h00, h10, h01, h11 at some s, the tangent ones
/// already scaled by the segment length): per axis h00·P₀ + h10·V₀ + h01·P₁ + h11·V₁, in this order.
inline vec3 hermite_combine(const hermite_knot& a, const hermite_knot& b, double h00, double h10, double h01,
                            double h11) {
  auto axis = [&](double p0, double m0, double p1, double m1) {
    return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
  };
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

/// Position on the segment a→b at s = offset / (b.frame - a.frame), 0 <= s <= 1.
/// Pure, deterministic; `offset` is frame time minus a.frame (exact for integer frames).
inline vec3 hermite_eval(const hermite_knot& a, const hermite_knot& b, double offset) {
  const hermite_basis h = hermite_basis_at(offset, double(b.frame - a.frame));
  return hermite_combine(a, b, h.h00, h.h10, h.h01, h.h11);
}

}  // namespace knotstream::codec
