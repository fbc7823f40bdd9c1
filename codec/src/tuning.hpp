#pragma once
// Encoder choices that do not affect the format (the decoder reads the grid from the descriptor).
// Measured on the corpus; see docs/resampling.md.
#include <array>

namespace knotstream::codec {

/// Position grid step as a fraction of the bound: below 2/√3 so that rounding one sample to the
/// grid stays within the bound (Euclidean), which makes a one-frame segment always feasible.
inline constexpr double k_position_step_factor = 1.1;  // 2/√3 = 1.1547
/// Tangent grid: position step / (factor × latency frames).
inline constexpr double k_tangent_divisor_per_frame = 0.25;
/// ... counting at most this many latency frames (long windows: 500 ms measured better capped).
inline constexpr std::int64_t k_tangent_divisor_latency_cap = 24;
/// Half-width of the local quadratic fit that estimates a knot's tangent, per latency frame.
inline constexpr double k_tangent_reach_per_latency = 0.5;
/// After a segment is chosen, move the end knot's values toward the prediction within the bound.
inline constexpr bool k_pull_to_prediction = false;
/// 1: positions only; 2: tangents too (measured: tangents pulled toward prediction ruin later fits).
inline constexpr int k_pull_passes = 1;
/// Lawson reweighting steps toward a minimax fit when least squares misses the bound.
inline constexpr int k_lawson_iterations = 0;
/// A segment fitted with a free end tangent replaces the honest-tangent one when longer by more
/// than this many frames (-1: never tried).
inline constexpr int k_general_margin = -1;
/// Start a run with honest tangents too (positions by least squares given them).
inline constexpr bool k_honest_start = true;
/// Ridge weights (per sample) pulling the fitted end knot toward its prediction; tried in order.
inline constexpr std::array<double, 3> k_extend_ridge = {1e-6, 0.03, 1.0};
inline constexpr std::array<double, 2> k_start_ridge = {1e-6, 0.03};

}  // namespace knotstream::codec
