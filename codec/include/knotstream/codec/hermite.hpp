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

/// Position on the segment a→b at s = offset / (b.frame - a.frame), 0 <= s <= 1.
/// Pure, deterministic; `offset` is frame time minus a.frame (exact for integer frames).
inline vec3 hermite_eval(const hermite_knot& a, const hermite_knot& b, double offset) {
  const double dt = double(b.frame - a.frame);
  const double s = offset / dt;
  const double s2 = s * s;
  const double s3 = s2 * s;
  const double h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
  const double h10 = (s3 - 2.0 * s2 + s) * dt;
  const double h01 = 3.0 * s2 - 2.0 * s3;
  const double h11 = (s3 - s2) * dt;
  return hermite_combine(a, b, h00, h10, h01, h11);
}

}  // namespace knotstream::codec
