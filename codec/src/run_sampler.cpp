#include "knotstream/codec/run_sampler.hpp"

#include <algorithm>

namespace knotstream::codec {

std::optional<vec3> run_sampler::locate(std::int64_t t) {
  // knot_decoder::sample's choice, found by walking: the last run whose first knot is at or
  // before t (find_run), then the first knot after t (evaluate_run).
  a_ = b_ = nullptr;
  if (runs_.empty()) return std::nullopt;
  while (run_ + 1 < runs_.size() && runs_[run_ + 1].knots.front().frame <= t) {
    ++run_;
    knot_ = 0;
  }
  const decoded_run& r = runs_[run_];
  const auto& k = r.knots;
  if (k.front().frame > t || t > k.back().frame) return std::nullopt;
  if (k.size() == 1) return k[0].position_mm;
  if (!r.moments_mm_per_frame2.empty()) return evaluate_run(r, double(t));  // natural kinds: rare, searched
  if (knot_ == 0) {  // first use of this run: search, then walk
    knot_ = std::size_t(std::upper_bound(k.begin(), k.end(), t,
                                         [](std::int64_t x, const hermite_knot& n) { return x < n.frame; }) -
                        k.begin());
  }
  while (knot_ < k.size() && k[knot_].frame <= t) ++knot_;
  if (knot_ == k.size()) return k.back().position_mm;
  a_ = &k[knot_ - 1];
  b_ = &k[knot_];
  row_ = basis_ != nullptr ? basis_->built_row(b_->frame - a_->frame) : nullptr;
  return at(t);
}

}  // namespace knotstream::codec
