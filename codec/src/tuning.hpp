#pragma once
// Encoder choices that do not affect the format (the decoder reads the grid from the descriptor).
// Measured on the corpus: the figures behind each value are in docs/notes/codec-measurements.md.
#include <array>
#include <cstdint>

namespace knotstream::codec {

/// Position grid step as a fraction of the bound: below 2/√3 so that rounding one sample to the
/// grid stays within the bound (Euclidean), which makes a one-frame segment always feasible.
inline constexpr double k_position_step_factor = 1.1;  // 2/√3 = 1.1547
/// Tangent grid: position step / (factor × latency frames).
inline constexpr double k_tangent_divisor_per_frame = 0.25;
/// ... counting at most this many latency frames (long windows: 500 ms measured better capped)
inline constexpr std::int64_t k_tangent_divisor_latency_cap = 24;
/// ... and at most the frames of this many seconds: the grid follows the time scale of the motion,
/// not the window. At latencies up to 100 ms it does not act.
inline constexpr double k_tangent_divisor_window_s = 0.150;
/// Half-width of the local quadratic fit that estimates a knot's tangent, per latency frame ...
inline constexpr double k_tangent_reach_per_latency = 0.5;
/// ... and at most the frames of this many seconds (the 100 ms value; below 100 ms it does not
/// act). Without it the fit at 500 ms spanned ±250 ms, far smoother than the motion.
inline constexpr double k_tangent_reach_s = 0.050;
/// Offline and sync file formats: knot value grid step as a fraction of the bound. Below 2/√3, so a
/// knot's own rounding stays within the bound and the greedy always terminates.
inline constexpr double k_natural_step_factor = 1.1;
/// The same for the sync file format, where a coarser grid adds key frames for every marker.
inline constexpr double k_sync_step_factor = 0.85;
/// Ridge weights (per sample) of the one-frame run start's 4-parameter fit; tried in order.
inline constexpr std::array<double, 2> k_start_ridge = {1e-6, 0.03};

}  // namespace knotstream::codec
