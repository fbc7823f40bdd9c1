#pragma once
/// \file
/// run_sampler: one channel's samples over consecutive frames, walking its decoded runs and their
/// segments once. Gives, bit for bit, what knot_decoder::sample gives frame by frame (the same
/// evaluation), without its two binary searches per sample: a live client reconstructing every
/// channel of every frame (session::sample_decoder) spends most of its time there otherwise.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "knotstream/codec/hermite.hpp"
#include "knotstream/codec/knot_decoder.hpp"

namespace knotstream::codec {

/// Not thread-safe; holds a view of the runs (valid while the decoder is not changed) and, if
/// given, of a basis table, only read (its built rows: the same samples, faster).
class run_sampler {
 public:
  explicit run_sampler(std::span<const decoded_run> runs, const hermite_basis_rows* basis = nullptr)
      : runs_(runs), basis_(basis) {}
  /// The sample at integer frame `t` (nullopt where no run covers it). Successive calls must not
  /// decrease t.
  [[nodiscard]] std::optional<vec3> at(std::int64_t t) {
    // The common case: t on the Hermite segment of the previous call.
    if (a_ != nullptr && t >= a_->frame && t < b_->frame) {
      const std::int64_t o = t - a_->frame;
      if (row_ != nullptr) {
        const hermite_basis& h = row_[o];
        return hermite_combine(*a_, *b_, h.h00, h.h10, h.h01, h.h11);
      }
      return hermite_eval(*a_, *b_, double(o));
    }
    return locate(t);
  }

 private:
  std::optional<vec3> locate(std::int64_t t);

  std::span<const decoded_run> runs_;
  const hermite_basis_rows* basis_;
  std::size_t run_ = 0;   // the last run starting at or before the previous t
  std::size_t knot_ = 0;  // within it: the first knot after the previous t
  // The Hermite segment a_→b_ holding the previous t, and its basis row (nullptr: computed).
  const hermite_knot* a_ = nullptr;
  const hermite_knot* b_ = nullptr;
  const hermite_basis* row_ = nullptr;
};

}  // namespace knotstream::codec
