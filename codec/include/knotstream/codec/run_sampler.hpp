#pragma once
/// \file
/// run_sampler: one channel's samples over consecutive frames, walking its decoded runs and their
/// segments once. Gives, bit for bit, what stream_decoder::sample gives frame by frame (the same
/// evaluation), without its two binary searches per sample: a live client reconstructing every
/// channel of every frame (client::sample_decoder) spends most of its time there otherwise.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "knotstream/codec/stream_decoder.hpp"

namespace knotstream::codec {

/// Not thread-safe; holds a view of the runs (valid while the decoder is not changed).
class run_sampler {
 public:
  explicit run_sampler(std::span<const decoded_run> runs) : runs_(runs) {}
  /// The sample at integer frame `t` (nullopt where no run covers it). Successive calls must not
  /// decrease t.
  [[nodiscard]] std::optional<vec3> at(std::int64_t t);

 private:
  std::span<const decoded_run> runs_;
  std::size_t run_ = 0;   // the last run starting at or before the previous t
  std::size_t knot_ = 0;  // within it: the first knot after the previous t
};

}  // namespace knotstream::codec
