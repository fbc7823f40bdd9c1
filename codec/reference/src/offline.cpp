// The paper's greedy knot insertion into an interpolating natural cubic spline, and the
// synchronous key-frame baseline. After each insertion the tridiagonal system is re-solved (O(K))
// but sample errors are recomputed only on segments whose end values or second derivatives
// changed bit for bit; far from the new knot they do not (the influence decays by ~0.27 per knot).
#include <algorithm>
#include <cmath>
#include <queue>

#include "knotstream/codec/natural_spline.hpp"
#include "knotstream/codec/offline.hpp"

namespace knotstream::codec {
namespace {

// A knot's value: the sample itself (the paper), or rounded to the grid of `step` mm (the offline
// and sync file formats: the greedy then measures the spline through the rounded values).
vec3 knot_value(const vec3& y, double step) {
  if (step == 0) return y;
  return {std::nearbyint(y.x / step) * step, std::nearbyint(y.y / step) * step, std::nearbyint(y.z / step) * step};
}

// Greedy over one run; `samples[i]` is frame i of the run.
struct run_state {
  std::span<const vec3> s;
  double step = 0;
  std::vector<std::int64_t> k;  // knot sample indices
  std::vector<vec3> y, m;
  std::vector<double> seg_err;      // per segment max error
  std::vector<std::int64_t> seg_arg;
  std::vector<double> cp;
  std::vector<vec3> dp;

  void eval_seg(std::size_t i) {
    double best = -1;
    std::int64_t arg = -1;
    for (std::int64_t f = k[i] + 1; f < k[i + 1]; ++f) {
      const double e = distance(natural_eval(k[i], k[i + 1], y[i], y[i + 1], m[i], m[i + 1], double(f)), s[std::size_t(f)]);
      if (e > best) {
        best = e;
        arg = f;
      }
    }
    seg_err[i] = best;
    seg_arg[i] = arg;
  }
  void init() {
    const auto n = std::int64_t(s.size());
    k = n == 1 ? std::vector<std::int64_t>{0} : std::vector<std::int64_t>{0, n - 1};
    y.clear();
    for (auto i : k) y.push_back(knot_value(s[std::size_t(i)], step));
    natural_moments(k, y, m, cp, dp);
    seg_err.assign(k.size() > 1 ? k.size() - 1 : 0, -1);
    seg_arg.assign(seg_err.size(), -1);
    for (std::size_t i = 0; i < seg_err.size(); ++i) eval_seg(i);
  }
  // Insert a knot at sample f, inside segment i.
  void insert(std::size_t i, std::int64_t f) {
    const std::vector<vec3> old_m = m;
    k.insert(k.begin() + std::ptrdiff_t(i) + 1, f);
    y.insert(y.begin() + std::ptrdiff_t(i) + 1, knot_value(s[std::size_t(f)], step));
    seg_err.insert(seg_err.begin() + std::ptrdiff_t(i) + 1, -1);
    seg_arg.insert(seg_arg.begin() + std::ptrdiff_t(i) + 1, -1);
    natural_moments(k, y, m, cp, dp);
    for (std::size_t j = 0; j + 1 < k.size(); ++j) {
      // Old index of knot j: j for j <= i, j - 1 for j > i + 1; knot i + 1 is new.
      auto old_index = [&](std::size_t q) -> std::ptrdiff_t {
        if (q <= i) return std::ptrdiff_t(q);
        if (q == i + 1) return -1;
        return std::ptrdiff_t(q) - 1;
      };
      const auto a = old_index(j), b = old_index(j + 1);
      const bool same = a >= 0 && b >= 0 && old_m[std::size_t(a)] == m[j] && old_m[std::size_t(b)] == m[j + 1];
      if (!same) eval_seg(j);
    }
  }
  // Largest error segment (ties: earliest), or npos.
  std::size_t worst() const {
    std::size_t w = seg_err.size();
    double best = -1;
    for (std::size_t i = 0; i < seg_err.size(); ++i)
      if (seg_err[i] > best) {
        best = seg_err[i];
        w = i;
      }
    return w;
  }
};

// Runs of valid samples of channel c: [begin, end) frame ranges. With a grid, samples beyond its
// range (2^44 steps, where int64 grid values and their rounding stop being exact) count as missing.
std::vector<std::pair<std::size_t, std::size_t>> runs_of(const trajectory& t, std::size_t c, double step) {
  std::vector<std::pair<std::size_t, std::size_t>> r;
  const double lim = step * double(k_max_grid_units);
  auto ok = [&](std::size_t q) {
    if (!t.is_valid(q, c)) return false;
    const vec3& p = t.at(q, c);
    if (!p.finite()) return false;
    return step == 0 || (std::fabs(p.x) < lim && std::fabs(p.y) < lim && std::fabs(p.z) < lim);
  };
  std::size_t f = 0;
  while (f < t.frames) {
    if (!ok(f)) {
      ++f;
      continue;
    }
    std::size_t e = f;
    while (e < t.frames && ok(e)) ++e;
    r.emplace_back(f, e);
    f = e;
  }
  return r;
}

// Largest error of a run reconstructed from its knots (run-local frames) with values on the grid.
double run_error(std::span<const vec3> samples, const std::vector<std::int64_t>& k, double step) {
  std::vector<vec3> vals;
  for (auto i : k) vals.push_back(knot_value(samples[std::size_t(i)], step));
  const auto rec = natural_spline_samples(k, vals);
  double e = 0;
  for (std::size_t i = 0; i < rec.size(); ++i) e = std::max(e, distance(rec[i], samples[i]));
  return e;
}

}  // namespace

std::vector<vec3> natural_spline_samples(std::span<const std::int64_t> frames, std::span<const vec3> values) {
  std::vector<vec3> out;
  if (frames.empty()) return out;
  if (frames.size() == 1) return {values[0]};
  std::vector<vec3> m, dp;
  std::vector<double> cp;
  natural_moments(frames, values, m, cp, dp);
  for (std::size_t i = 0; i + 1 < frames.size(); ++i)
    for (std::int64_t f = frames[i]; f < frames[i + 1]; ++f)
      out.push_back(natural_eval(frames[i], frames[i + 1], values[i], values[i + 1], m[i], m[i + 1], double(f)));
  out.push_back(values.back());
  return out;
}

std::vector<std::int64_t> resample_run(std::span<const vec3> samples, double bound, double step) {
  if (samples.empty()) return {};
  run_state r{samples, step, {}, {}, {}, {}, {}, {}, {}};
  r.init();
  for (;;) {
    const std::size_t w = r.worst();
    if (w == r.seg_err.size() || !(r.seg_err[w] > bound)) break;
    r.insert(w, r.seg_arg[w]);
  }
  return r.k;
}

std::vector<std::int64_t> remove_redundant_knots(std::span<const vec3> samples, std::vector<std::int64_t> k,
                                                 double bound, double step) {
  for (;;) {
    double best = 0;
    std::size_t at = 0;
    std::vector<std::int64_t> q;
    for (std::size_t i = 1; i + 1 < k.size(); ++i) {
      q = k;
      q.erase(q.begin() + std::ptrdiff_t(i));
      const double e = run_error(samples, q, step);
      if (e <= bound && (at == 0 || e < best)) {
        best = e;
        at = i;
      }
    }
    if (at == 0) return k;
    k.erase(k.begin() + std::ptrdiff_t(at));
  }
}

offline_result resample_offline(const trajectory& t, double bound, double step) {
  offline_result res;
  res.step_mm = step;
  std::vector<vec3> buf;
  for (std::size_t c = 0; c < t.marker_count(); ++c) {
    for (auto [b, e] : runs_of(t, c, step)) {
      buf.clear();
      for (std::size_t f = b; f < e; ++f) buf.push_back(t.at(f, c));
      auto k = resample_run(buf, bound, step);
      res.max_error_mm = std::max(res.max_error_mm, run_error(buf, k, step));
      for (auto& i : k) i += std::int64_t(b);
      res.total_knots += k.size();
      res.runs.push_back({c, std::move(k)});
    }
  }
  const double n = double(t.marker_count());
  res.paper_cr = res.total_knots ? (n + 1) * double(t.frames) / (2.0 * double(res.total_knots)) : 0;
  return res;
}

sync_result resample_sync(const trajectory& t, double bound, double step) {
  // One run_state per marker run; a key frame inserts a knot into every run containing it.
  struct owned {
    std::size_t channel;
    std::size_t begin;
    std::vector<vec3> samples;
    run_state st;
  };
  std::vector<owned> runs;
  std::vector<std::uint8_t> key(t.frames, 0);
  for (std::size_t c = 0; c < t.marker_count(); ++c)
    for (auto [b, e] : runs_of(t, c, step)) {
      owned o{c, b, {}, {}};
      for (std::size_t f = b; f < e; ++f) o.samples.push_back(t.at(f, c));
      runs.push_back(std::move(o));
      key[b] = 1;
      key[e - 1] = 1;
    }
  // Shared key frames start as every run end; each run must hold every key frame inside it.
  std::vector<std::vector<std::size_t>> by_frame(t.frames);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    auto& o = runs[r];
    o.st.s = o.samples;
    o.st.step = step;
    std::vector<std::int64_t> k;
    for (std::size_t f = o.begin; f < o.begin + o.samples.size(); ++f)
      if (key[f]) k.push_back(std::int64_t(f - o.begin));
    o.st.k = k;
    o.st.y.clear();
    for (auto i : k) o.st.y.push_back(knot_value(o.samples[std::size_t(i)], step));
    natural_moments(o.st.k, o.st.y, o.st.m, o.st.cp, o.st.dp);
    o.st.seg_err.assign(k.size() > 1 ? k.size() - 1 : 0, -1);
    o.st.seg_arg.assign(o.st.seg_err.size(), -1);
    for (std::size_t i = 0; i < o.st.seg_err.size(); ++i) o.st.eval_seg(i);
    for (std::size_t f = o.begin; f < o.begin + o.samples.size(); ++f) by_frame[f].push_back(r);
  }
  using item = std::pair<double, std::size_t>;
  std::priority_queue<item> heap;
  auto push = [&](std::size_t r) {
    const std::size_t w = runs[r].st.worst();
    if (w < runs[r].st.seg_err.size()) heap.push({runs[r].st.seg_err[w], r});
  };
  for (std::size_t r = 0; r < runs.size(); ++r) push(r);
  while (!heap.empty()) {
    auto [err, r] = heap.top();
    heap.pop();
    const std::size_t w = runs[r].st.worst();
    if (w >= runs[r].st.seg_err.size() || runs[r].st.seg_err[w] != err) continue;  // stale
    if (!(err > bound)) break;
    const std::size_t frame = runs[r].begin + std::size_t(runs[r].st.seg_arg[w]);
    key[frame] = 1;
    for (std::size_t q : by_frame[frame]) {
      auto& st = runs[q].st;
      const auto local = std::int64_t(frame - runs[q].begin);
      auto it = std::lower_bound(st.k.begin(), st.k.end(), local);
      if (it != st.k.end() && *it == local) continue;
      st.insert(std::size_t(it - st.k.begin()) - 1, local);
      push(q);
    }
  }
  sync_result res;
  res.step_mm = step;
  for (std::size_t f = 0; f < t.frames; ++f)
    if (key[f]) res.key_frames.push_back(std::int64_t(f));
  for (auto& o : runs) {
    res.max_error_mm = std::max(res.max_error_mm, run_error(o.samples, o.st.k, step));
    std::vector<std::int64_t> k = o.st.k;
    for (auto& i : k) i += std::int64_t(o.begin);
    res.total_knots += k.size();
    res.runs.push_back({o.channel, std::move(k)});
  }
  res.paper_cr = res.key_frames.empty() ? 0 : double(t.frames) / double(res.key_frames.size());
  return res;
}

trajectory reconstruct_offline(const trajectory& original, std::span<const offline_run> runs, double step) {
  trajectory t;
  t.rate_hz = original.rate_hz;
  t.first_frame = original.first_frame;
  t.labels = original.labels;
  t.resize(original.frames);
  for (const auto& run : runs) {
    std::vector<vec3> vals;
    for (auto f : run.knot_frames) vals.push_back(knot_value(original.at(std::size_t(f), run.channel), step));
    std::vector<std::int64_t> local;
    for (auto f : run.knot_frames) local.push_back(f - run.knot_frames.front());
    const auto rec = natural_spline_samples(local, vals);
    for (std::size_t i = 0; i < rec.size(); ++i) {
      const std::size_t f = std::size_t(run.knot_frames.front()) + i;
      t.positions_mm[t.index(f, run.channel)] = rec[i];
      t.valid[t.index(f, run.channel)] = 1;
    }
  }
  return t;
}

trajectory reconstruct_offline(const trajectory& original, const offline_result& r) {
  return reconstruct_offline(original, r.runs, r.step_mm);
}

}  // namespace knotstream::codec
