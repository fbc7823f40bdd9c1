#include "knotstream/codec/run_sampler.hpp"

#include <algorithm>

#include "knotstream/codec/hermite.hpp"

namespace knotstream::codec {

std::optional<vec3> run_sampler::at(std::int64_t t) {
  // stream_decoder::sample's choice, found by walking: the last run whose first knot is at or
  // before t (find_run), then the first knot after t (evaluate_run).
  if (runs_.empty()) return std::nullopt;
  while (run_ + 1 < runs_.size() && runs_[run_ + 1].knots.front().frame <= t) {
    ++run_;
    knot_ = 0;
  }
  const decoded_run& r = runs_[run_];
  const auto& k = r.knots;
  if (k.front().frame > t || t > k.back().frame) return std::nullopt;
  const double x = double(t);
  if (k.size() == 1) return k[0].position_mm;
  if (!r.moments_mm_per_frame2.empty()) return evaluate_run(r, x);  // natural kinds: rare, searched
  if (knot_ == 0) {  // first use of this run: search, then walk
    knot_ = std::size_t(std::upper_bound(k.begin(), k.end(), t,
                                         [](std::int64_t x, const hermite_knot& n) { return x < n.frame; }) -
                        k.begin());
  }
  while (knot_ < k.size() && k[knot_].frame <= t) ++knot_;
  if (knot_ == k.size()) return k.back().position_mm;
  const hermite_knot& a = k[knot_ - 1];
  return hermite_eval(a, k[knot_], x - double(a.frame));
}

}  // namespace knotstream::codec
