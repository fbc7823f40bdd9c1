#pragma once
/// \file
/// tiled_recording: an N-marker recording at any frame rate made of real corpus recordings, for
/// the end-to-end benchmark (docs/performance.md, "Marker data").
///
/// Each source file keeps its own markers and real motion. A source is read through a time
/// window of `window_s` seconds played forward then backward (a "ping-pong" of period
/// 2 × window_s), so the result loops seamlessly at that period: positions are continuous, only
/// the velocity reverses at the turning points. Every file gets its own start within the file
/// and its own phase, so the turning points of different files fall at different instants.
/// Frames at the target rate are interpolated in time (Catmull-Rom through the four nearest
/// source samples; linear next to a gap; invalid when either neighbour is invalid). When the
/// files hold fewer markers than asked, they are used again as copies shifted by 1.5 m along y
/// per copy and with another phase. Pure: no file I/O.

#include <cstddef>
#include <string>
#include <vector>

#include "knotstream/core/trajectory.hpp"

namespace knotstream::bench {

/// One source recording and its name (for labels and the JSON result).
struct tile_source {
  std::string name;
  trajectory recording;
};

/// Where each channel of a tiled recording comes from.
struct tile_channel {
  std::size_t source = 0;  ///< index into the sources
  std::size_t marker = 0;  ///< marker of that source
  std::size_t copy = 0;    ///< 0: the original position; c: shifted by c × 1.5 m along y
};

/// The corpus files e2e_bench builds its recordings from, in channel order (docs/performance.md,
/// "Marker data").
inline const std::vector<std::string>& default_tile_sources() {
  static const std::vector<std::string> names = {"marche281.c3d", "Walking_Hybrid_2.c3d",
                                                 "Sample_Jump2.c3d", "SprintMotion.trc", "Vicon.c3d"};
  return names;
}

/// Options of make_tiled_recording.
struct tile_options {
  std::size_t markers = 50;
  double rate_hz = 120;
  double window_s = 2.0;  ///< played forward then backward: the result's period is 2 × window_s
};

/// The tiled recording (first_frame 1, labels "<source>:<label>" and "#<copy>" for copies) and
/// where each channel came from. Sources must be at least window_s long (asserted by the
/// caller: make_tiled_recording returns an empty trajectory otherwise).
struct tiled_recording {
  trajectory recording;
  std::vector<tile_channel> channels;
};

/// Build it. Deterministic: the same sources and options give the same samples.
[[nodiscard]] tiled_recording make_tiled_recording(const std::vector<tile_source>& sources,
                                                   const tile_options& options);

}  // namespace knotstream::bench
