#pragma once
// Encoder choices that do not affect the format (the decoder reads the grid from the descriptor).
// Measured on the corpus; see docs/resampling.md (alternatives tried and rejected are listed there).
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
/// not the window. 500 ms, 0.1/0.5/1/2 cm: 20.56/55.93/80.93/117.06x with latency frames alone,
/// 21.49/57.92/82.60/117.71x (100 ms: 22.04/57.97/81.84/115.82x; 200 ms: 21.09/57.34/82.59/118.48x).
/// At latencies up to 100 ms it does not act.
inline constexpr double k_tangent_divisor_window_s = 0.150;
/// Half-width of the local quadratic fit that estimates a knot's tangent, per latency frame ...
inline constexpr double k_tangent_reach_per_latency = 0.5;
/// ... and at most the frames of this many seconds (the 100 ms value; below 100 ms it does not
/// act). Without it the fit at 500 ms spanned ±250 ms, far smoother than the motion: 500 ms gave
/// 16.34/47.13/71.75/107.37x, below 100 ms's 22.37/55.34/76.34/105.14x at 0.1–1 cm; with it
/// 20.56/55.93/80.93/117.06x. (40 ms: 100 ms 22.68/55.44/76.66/105.44x, by −8 % to +5 % per file;
/// not taken, so that the default latency's streams stay as they were tuned.)
inline constexpr double k_tangent_reach_s = 0.050;
/// Offline and sync file formats: knot value grid step as a fraction of the bound. Below 2/√3, so a
/// knot's own rounding stays within the bound and the greedy always terminates. Measured (offline,
/// 22 recordings, byte ratio at 0.1/0.5/1/2 cm): 0.35: 23.2/57.6/81.4/111.8; 0.5 (the issue's
/// column-4 grid): 25.0/61.3/87.1/119.5; 0.7: 26.7/64.5/92.0/126.8; 0.9: 28.0/66.3/95.1/131.5;
/// 1.1: 28.6/66.2/95.0/131.8.
inline constexpr double k_natural_step_factor = 1.1;
/// The same for the sync file format, where a coarser grid adds key frames for every marker.
/// Measured (sync): 0.3: 15.5/34.2/51.7/73.3; 0.5: 18.1/38.6/58.8/84.3; 0.7: 20.0/40.7/62.6/92.0;
/// 0.85: 21.1/41.0/62.9/93.4; 1.1: 21.8/37.5/50.0/70.3.
inline constexpr double k_sync_step_factor = 0.85;
/// Ridge weights (per sample) of the one-frame run start's 4-parameter fit; tried in order.
inline constexpr std::array<double, 2> k_start_ridge = {1e-6, 0.03};

}  // namespace knotstream::codec
