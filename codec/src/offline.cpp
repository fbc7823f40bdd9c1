// The paper's greedy knot insertion into an interpolating natural cubic spline, and the
// synchronous key-frame baseline. After each insertion the tridiagonal system is re-solved (O(K))
// but sample errors are recomputed only on segments whose end values or second derivatives
// changed bit for bit; far from the new knot they do not (the influence decays by ~0.27 per knot).
#include <algorithm>
#include <cmath>
#include <queue>

#include "knotstream/codec/offline.hpp"

namespace knotstream::codec {
namespace {

// Second derivatives of the natural spline through (x[i], y[i]); Thomas algorithm, 3 axes at once.
void solve_moments(const std::vector<std::int64_t>& x, const std::vector<vec3>& y, std::vector<vec3>& m,
                   std::vector<double>& cp, std::vector<vec3>& dp) {
  const std::size_t n = x.size();
  m.assign(n, vec3{});
  if (n < 3) return;
  cp.assign(n, 0.0);
  dp.assign(n, vec3{});
  // Interior rows i = 1..n-2: h0 M[i-1] + 2(h0+h1) M[i] + h1 M[i+1] = 6((y[i+1]-y[i])/h1 - (y[i]-y[i-1])/h0)
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = double(x[i] - x[i - 1]), h1 = double(x[i + 1] - x[i]);
    const vec3 r = 6.0 * ((1.0 / h1) * (y[i + 1] - y[i]) - (1.0 / h0) * (y[i] - y[i - 1]));
    const double b = 2.0 * (h0 + h1);
    const double a = i > 1 ? h0 : 0.0;
    const double denom = b - a * cp[i - 1];
    cp[i] = h1 / denom;
    const vec3 prev = i > 1 ? dp[i - 1] : vec3{};
    dp[i] = (1.0 / denom) * (r - a * prev);
  }
  m[n - 2] = dp[n - 2];
  for (std::size_t i = n - 2; i-- > 1;) m[i] = dp[i] - cp[i] * m[i + 1];
}

vec3 eval_segment(std::int64_t xa, std::int64_t xb, const vec3& ya, const vec3& yb, const vec3& ma,
                  const vec3& mb, std::int64_t f) {
  const double h = double(xb - xa);
  const double A = double(xb - f) / h, B = double(f - xa) / h;
  const double ca = (A * A * A - A) * h * h / 6.0, cb = (B * B * B - B) * h * h / 6.0;
  return A * ya + B * yb + ca * ma + cb * mb;
}

// Greedy over one run; `samples[i]` is frame i of the run.
struct run_state {
  std::span<const vec3> s;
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
      const double e = distance(eval_segment(k[i], k[i + 1], y[i], y[i + 1], m[i], m[i + 1], f), s[std::size_t(f)]);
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
    for (auto i : k) y.push_back(s[std::size_t(i)]);
    solve_moments(k, y, m, cp, dp);
    seg_err.assign(k.size() > 1 ? k.size() - 1 : 0, -1);
    seg_arg.assign(seg_err.size(), -1);
    for (std::size_t i = 0; i < seg_err.size(); ++i) eval_seg(i);
  }
  // Insert a knot at sample f, inside segment i.
  void insert(std::size_t i, std::int64_t f) {
    const std::vector<vec3> old_m = m;
    k.insert(k.begin() + std::ptrdiff_t(i) + 1, f);
    y.insert(y.begin() + std::ptrdiff_t(i) + 1, s[std::size_t(f)]);
    seg_err.insert(seg_err.begin() + std::ptrdiff_t(i) + 1, -1);
    seg_arg.insert(seg_arg.begin() + std::ptrdiff_t(i) + 1, -1);
    solve_moments(k, y, m, cp, dp);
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

// Runs of valid samples of channel c: [begin, end) frame ranges.
std::vector<std::pair<std::size_t, std::size_t>> runs_of(const trajectory& t, std::size_t c) {
  std::vector<std::pair<std::size_t, std::size_t>> r;
  std::size_t f = 0;
  while (f < t.frames) {
    auto ok = [&](std::size_t q) { return t.is_valid(q, c) && t.at(q, c).finite(); };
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

}  // namespace

std::vector<vec3> natural_spline_samples(std::span<const std::int64_t> frames, std::span<const vec3> values) {
  std::vector<vec3> out;
  if (frames.empty()) return out;
  if (frames.size() == 1) return {values[0]};
  std::vector<std::int64_t> x(frames.begin(), frames.end());
  std::vector<vec3> y(values.begin(), values.end()), m, dp;
  std::vector<double> cp;
  solve_moments(x, y, m, cp, dp);
  for (std::size_t i = 0; i + 1 < x.size(); ++i)
    for (std::int64_t f = x[i]; f < x[i + 1]; ++f) out.push_back(eval_segment(x[i], x[i + 1], y[i], y[i + 1], m[i], m[i + 1], f));
  out.push_back(y.back());
  return out;
}

std::vector<std::int64_t> resample_run(std::span<const vec3> samples, double bound) {
  if (samples.empty()) return {};
  run_state r{samples, {}, {}, {}, {}, {}, {}, {}};
  r.init();
  for (;;) {
    const std::size_t w = r.worst();
    if (w == r.seg_err.size() || !(r.seg_err[w] > bound)) break;
    r.insert(w, r.seg_arg[w]);
  }
  return r.k;
}

offline_result resample_offline(const trajectory& t, double bound) {
  offline_result res;
  std::vector<vec3> buf;
  for (std::size_t c = 0; c < t.marker_count(); ++c) {
    for (auto [b, e] : runs_of(t, c)) {
      buf.clear();
      for (std::size_t f = b; f < e; ++f) buf.push_back(t.at(f, c));
      auto k = resample_run(buf, bound);
      std::vector<std::int64_t> frames;
      std::vector<vec3> vals;
      for (auto i : k) {
        frames.push_back(std::int64_t(b) + i);
        vals.push_back(buf[std::size_t(i)]);
      }
      const auto rec = natural_spline_samples(k, vals);
      for (std::size_t i = 0; i < rec.size(); ++i) res.max_error_mm = std::max(res.max_error_mm, distance(rec[i], buf[i]));
      res.total_knots += frames.size();
      res.runs.push_back({c, std::move(frames)});
    }
  }
  const double n = double(t.marker_count());
  res.paper_cr = res.total_knots ? (n + 1) * double(t.frames) / (2.0 * double(res.total_knots)) : 0;
  return res;
}

sync_result resample_sync(const trajectory& t, double bound) {
  // One run_state per marker run; a key frame inserts a knot into every run containing it.
  struct owned {
    std::size_t begin;
    std::vector<vec3> samples;
    run_state st;
  };
  std::vector<owned> runs;
  std::vector<std::uint8_t> key(t.frames, 0);
  for (std::size_t c = 0; c < t.marker_count(); ++c)
    for (auto [b, e] : runs_of(t, c)) {
      owned o{b, {}, {}};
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
    std::vector<std::int64_t> k;
    for (std::size_t f = o.begin; f < o.begin + o.samples.size(); ++f)
      if (key[f]) k.push_back(std::int64_t(f - o.begin));
    o.st.k = k;
    o.st.y.clear();
    for (auto i : k) o.st.y.push_back(o.samples[std::size_t(i)]);
    solve_moments(o.st.k, o.st.y, o.st.m, o.st.cp, o.st.dp);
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
  for (std::size_t f = 0; f < t.frames; ++f)
    if (key[f]) res.key_frames.push_back(std::int64_t(f));
  for (auto& o : runs) {
    std::vector<vec3> vals;
    for (auto i : o.st.k) vals.push_back(o.samples[std::size_t(i)]);
    const auto rec = natural_spline_samples(o.st.k, vals);
    for (std::size_t i = 0; i < rec.size(); ++i) res.max_error_mm = std::max(res.max_error_mm, distance(rec[i], o.samples[i]));
  }
  res.paper_cr = res.key_frames.empty() ? 0 : double(t.frames) / double(res.key_frames.size());
  return res;
}

trajectory reconstruct_offline(const trajectory& original, const offline_result& r) {
  trajectory t;
  t.rate_hz = original.rate_hz;
  t.first_frame = original.first_frame;
  t.labels = original.labels;
  t.resize(original.frames);
  for (const auto& run : r.runs) {
    std::vector<vec3> vals;
    for (auto f : run.knot_frames) vals.push_back(original.at(std::size_t(f), run.channel));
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

}  // namespace knotstream::codec
