#pragma once
/// \file
/// The seed paper's algorithm, as a reference (Shi et al. 2012, "Adaptive Asynchronous Sampling
/// Based Motion Data Compression"): per marker and per run of valid samples, greedy knot
/// insertion into an interpolating natural cubic spline over frame index until every sample is
/// within ErrLim (Euclidean); and the synchronous baseline with one shared key-frame set.
/// Offline: it needs the whole recording. Pure and deterministic; never throws except bad_alloc.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/core/vec3.hpp"

namespace knotstream::codec {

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
};

/// Result of the synchronous baseline (shared key frames).
struct sync_result {
  std::vector<std::int64_t> key_frames;  ///< sorted, distinct
  double max_error_mm = 0;
  double paper_cr = 0;                   ///< frames / |K|
};

/// Natural cubic spline through (frames[i], values[i]) (frames strictly increasing), evaluated
/// at every integer frame from frames.front() to frames.back(). One or two knots: constant/line.
std::vector<vec3> natural_spline_samples(std::span<const std::int64_t> frames,
                                         std::span<const vec3> values);

/// The paper's asynchronous greedy over every marker and run of `t`.
offline_result resample_offline(const trajectory& t, double error_bound_mm);
/// The greedy on one run of consecutive samples (frame 0..samples.size()-1); returns knot indices.
std::vector<std::int64_t> resample_run(std::span<const vec3> samples, double error_bound_mm);
/// The synchronous baseline: a frame becomes a key frame when the worst sample of any marker
/// needs it (greedy on the largest error over all markers); every run end is a key frame.
sync_result resample_sync(const trajectory& t, double error_bound_mm);
/// Reconstruct a trajectory from offline runs (invalid outside runs), for checks and plots.
trajectory reconstruct_offline(const trajectory& original, const offline_result& r);

}  // namespace knotstream::codec
