#pragma once
/// \file
/// vec3: a 3D position in millimetres (the project's one unit of length).

#include <cmath>

namespace knotstream {

/// A point or displacement in millimetres. Plain value type.
struct vec3 {
  double x = 0, y = 0, z = 0;

  friend constexpr vec3 operator+(vec3 a, vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr vec3 operator-(vec3 a, vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr vec3 operator*(double s, vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
  friend constexpr bool operator==(vec3 a, vec3 b) = default;

  /// True when no coordinate is NaN or infinite.
  [[nodiscard]] bool finite() const { return std::isfinite(x) && std::isfinite(y) && std::isfinite(z); }
};

/// Euclidean length, computed as the error checks compute it (no fused multiply-add: see
/// cmake/knotstream_warnings.cmake).
inline double norm(vec3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
inline double distance(vec3 a, vec3 b) { return norm(a - b); }

}  // namespace knotstream
