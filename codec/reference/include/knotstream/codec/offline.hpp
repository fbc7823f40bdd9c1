#pragma once
/// \file
/// The seed paper's algorithm, as a reference (Shi et al. 2012, "Adaptive Asynchronous Sampling
/// Based Motion Data Compression"): per marker and per run of valid samples, greedy knot
/// insertion into an interpolating natural cubic spline over frame index until every sample is
/// within ErrLim (Euclidean); and the synchronous baseline with one shared key-frame set.
/// Offline: it needs the whole recording. Pure and deterministic; never throws except bad_alloc.
///
/// Every function takes an optional grid step (mm). 0 (the default) is the paper: knot values are
/// the samples. A positive step rounds each knot value to the grid (what the offline and sync file
/// formats store, natural_codec.hpp) and the greedy measures the spline through the rounded
/// values, so the bound holds with quantisation included; samples beyond the grid's range
/// (k_max_grid_units steps) then count as missing.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

/// Largest |coordinate| / step a gridded knot value may have (int64 grid values, exact doubles).
inline constexpr std::int64_t k_max_grid_units = std::int64_t(1) << 44;

/// Knots of one run of one marker: frame indices (sorted, first and last sample of the run
/// included); knot values are the samples at those frames.
struct offline_run {
  std::size_t channel = 0;
  std::vector<std::int64_t> knot_frames;
};

/// Result of the asynchronous (per-marker) greedy.
struct offline_result {
  std::vector<offline_run> runs;  ///< every run of every marker, by channel then time
  std::size_t total_knots = 0;    ///< Σ knots over all runs
  double max_error_mm = 0;        ///< largest reconstruction error of any valid sample
  double paper_cr = 0;            ///< (N+1)·frames / (2·Σknots)
  double step_mm = 0;             ///< grid step of the knot values (0: the samples themselves)
};

/// Result of the synchronous baseline (shared key frames).
struct sync_result {
  std::vector<std::int64_t> key_frames;  ///< sorted, distinct
  std::vector<offline_run> runs;         ///< every run: its knots are the key frames inside it
  std::size_t total_knots = 0;           ///< Σ knots over all runs
  double max_error_mm = 0;
  double paper_cr = 0;                   ///< frames / |K|
  double step_mm = 0;                    ///< grid step of the knot values (0: the samples themselves)
};

/// Natural cubic spline through (frames[i], values[i]) (frames strictly increasing), evaluated
/// at every integer frame from frames.front() to frames.back(). One or two knots: constant/line.
std::vector<vec3> natural_spline_samples(std::span<const std::int64_t> frames,
                                         std::span<const vec3> values);

/// The paper's asynchronous greedy over every marker and run of `t`.
offline_result resample_offline(const trajectory& t, double error_bound_mm, double step_mm = 0);
/// The greedy on one run of consecutive samples (frame 0..samples.size()-1); returns knot indices.
std::vector<std::int64_t> resample_run(std::span<const vec3> samples, double error_bound_mm, double step_mm = 0);
/// Not the paper: a knot-removal pass after the greedy (documented addition, never used by
/// resample_offline nor the file formats). Repeatedly removes the interior knot whose removal
/// leaves the smallest largest error, while that error stays within the bound (ties: the earliest
/// knot). O(K²·n) full re-solves: for tests and small runs. On samples of a natural spline at a
/// bound far below its amplitude, the greedy's knots contain the generating ones and this pass
/// recovers exactly those (docs/resampling.md).
std::vector<std::int64_t> remove_redundant_knots(std::span<const vec3> samples, std::vector<std::int64_t> knots,
                                                 double error_bound_mm, double step_mm = 0);
/// The synchronous baseline: a frame becomes a key frame when the worst sample of any marker
/// needs it (greedy on the largest error over all markers); every run end is a key frame.
sync_result resample_sync(const trajectory& t, double error_bound_mm, double step_mm = 0);
/// Reconstruct a trajectory from runs (invalid outside runs), knot values taken from `original`
/// and rounded to the grid of `step_mm` (0: as they are), for checks and plots.
trajectory reconstruct_offline(const trajectory& original, std::span<const offline_run> runs, double step_mm);
/// Same, from an offline result (its runs and step).
trajectory reconstruct_offline(const trajectory& original, const offline_result& r);

}  // namespace knotstream::codec
