// The streaming encoder: per channel, a window of uncovered samples; at each batch boundary every
// channel commits the longest cubic Hermite segments it can prove within the bound (through
// hermite_eval on the dequantised knots, exactly as the decoder evaluates), until every sample
// that would otherwise exceed the latency bound is covered.
#include <algorithm>
#include <cmath>
#include <limits>

#include "knotstream/codec/hermite.hpp"
#include "knotstream/codec/stream_encoder.hpp"
#include "stream_format.hpp"
#include "tuning.hpp"

namespace knotstream::codec {
namespace {

using detail::event;
using detail::event_kind;
using grid3 = std::array<std::int64_t, 3>;

struct pending_sample {
  std::int64_t frame;
  vec3 p;
};

struct channel {
  detail::channel_state st;     // after the commits made so far
  detail::channel_state coded;  // as the decoder knows it (advanced while coding a batch)
  hermite_knot last;  // dequantised st (when in_run)
  std::vector<pending_sample> pending;
  std::vector<pending_sample> hist;  // the run's last covered samples, for tangent estimates
  std::vector<event> events;
  std::int64_t gap_start = 0;
};

double comp(const vec3& v, int a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }

using basis = hermite_basis;
basis basis_at(std::int64_t k, std::int64_t d) { return hermite_basis_at(double(k), double(d)); }

// Solve the n×n system (n <= 4) with three right-hand sides by Gaussian elimination with partial
// pivoting. False when singular. A template so that each size is unrolled (same operations, in
// the same order, as the loop form).
template <int n>
bool solve(double a[4][4], double b[4][3]) {
  for (int c = 0; c < n; ++c) {
    int piv = c;
    for (int r = c + 1; r < n; ++r)
      if (std::fabs(a[r][c]) > std::fabs(a[piv][c])) piv = r;
    if (!(std::fabs(a[piv][c]) > 1e-300)) return false;
    if (piv != c) {
      for (int k = 0; k < n; ++k) std::swap(a[c][k], a[piv][k]);
      for (int k = 0; k < 3; ++k) std::swap(b[c][k], b[piv][k]);
    }
    for (int r = c + 1; r < n; ++r) {
      const double f = a[r][c] / a[c][c];
      for (int k = c; k < n; ++k) a[r][k] -= f * a[c][k];
      for (int k = 0; k < 3; ++k) b[r][k] -= f * b[c][k];
    }
  }
  for (int c = n - 1; c >= 0; --c) {
    for (int k = 0; k < 3; ++k) {
      double s = b[c][k];
      for (int j = c + 1; j < n; ++j) s -= a[c][j] * b[j][k];
      b[c][k] = s / a[c][c];
    }
  }
  return true;
}

}  // namespace

struct stream_encoder::impl {
  codec_descriptor d;
  double bound = 0, qp = 0, qv = 0;
  double bound_sq = 0;  // the largest x with sqrt(x) <= bound (see verify)
  // Hermite basis at every (offset k, segment length d) with d <= basis_cap: row d starts at
  // d(d+1)/2. The same expressions as hermite_eval, so the same bits, without a division and the
  // cubic per sample.
  std::int64_t basis_cap = 0;
  std::vector<basis> basis_tab;
  // Σ over k = 1..d of h01², h01·h10, h01·h11 (the end-position least squares of fit_extend).
  struct lsq_sums {
    double s01 = 0, s10 = 0, s11 = 0;
    void add(const basis& h) {
      s01 += h.h01 * h.h01;
      s10 += h.h01 * h.h10;
      s11 += h.h01 * h.h11;
    }
  };
  std::vector<lsq_sums> lsq_tab;  // [d], d <= basis_cap
  const basis& basis_of(std::int64_t k, std::int64_t d) const { return basis_tab[std::size_t(d * (d + 1) / 2 + k)]; }
  basis basis_get(std::int64_t k, std::int64_t d) const { return d <= basis_cap ? basis_of(k, d) : basis_at(k, d); }
  detail::round_divider divisor{1};
  detail::grammar_options grammar;
  std::int64_t latency = 0, batch_len = 1, tangent_reach = 4;
  std::vector<channel> ch;
  detail::models models;
  bool reset_next = false;
  bool started = false;
  std::int64_t next_frame = 0;      // next frame index expected from push
  std::int64_t batch_first = 0;     // first frame of the batch being collected
  std::int64_t decoder_expected = 0;
  std::int64_t batch_now = 0;       // frame at which the current batch is emitted
  std::uint32_t batch_knots = 0;
  std::uint64_t batch_count = 0;    // batches emitted (the channels' turns, see emit_batch)
  std::vector<gap_event> batch_gaps;
  encoder_stats stats;

  // ---- grid helpers -------------------------------------------------------------------------
  std::int64_t qpos(double x) const {
    if (!std::isfinite(x)) return 0;
    const double u = std::nearbyint(x / qp);
    const double lim = double(detail::k_max_position_units) * 2.0;
    return std::int64_t(std::clamp(u, -lim, lim));
  }
  std::int64_t qtan(double x) const {
    if (!std::isfinite(x)) return 0;
    const double u = std::nearbyint(x / qv);
    const double lim = double(detail::k_max_tangent_units);
    return std::int64_t(std::clamp(u, -lim, lim));
  }
  hermite_knot knot(std::int64_t frame, const grid3& p, const grid3& v) const {
    return detail::dequantise(frame, p, v, qp, qv);
  }
  // The decoder's reconstruction of samples [first, first + count) against the segment a→b.
  // On success `worst` receives the largest error of the segment (what the decoder will give).
  bool verify(const hermite_knot& a, const hermite_knot& b, const pending_sample* s,
              std::size_t count, double& worst) const {
    // distance() is sqrt of the sum of squares; sqrt is correctly rounded, hence monotonic, so
    // distance <= bound exactly when the sum <= bound_sq, and the largest distance is the sqrt
    // of the largest sum: the same decisions and the same worst error, without a sqrt per sample.
    double w = 0;
    const std::int64_t dt = b.frame - a.frame;
    auto check = [&](const vec3& r, const vec3& p) {
      const vec3 d = r - p;
      const double e2 = d.x * d.x + d.y * d.y + d.z * d.z;
      w = std::max(w, e2);
      return e2 <= bound_sq;
    };
    if (dt <= basis_cap) {  // hermite_eval's arithmetic, its basis from the table
      const basis* row = &basis_of(0, dt);
      for (std::size_t i = 0; i < count; ++i) {
        const basis& h = row[s[i].frame - a.frame];
        if (!check(hermite_combine(a, b, h.h00, h.h10, h.h01, h.h11), s[i].p)) return false;
      }
    } else {
      for (std::size_t i = 0; i < count; ++i)
        if (!check(hermite_eval(a, b, double(s[i].frame - a.frame)), s[i].p)) return false;
    }
    worst = std::sqrt(w);
    return true;
  }

  // Tangent at frame j from a local quadratic least-squares fit over the run's samples within
  // tangent_reach frames of j (covered history and the window), from the prefix sums `ts` that
  // build_sums made of them. The moments of the frame offsets are integers (exact in double); the
  // data sums are differences of prefix sums, so every candidate frame costs O(1), not O(reach).
  struct tangent_sums {
    std::int64_t base = 0;  // frame of index 0
    std::int64_t n = 0;     // samples (consecutive frames base .. base + n - 1)
    vec3 ref;               // sums are of y - ref (the first sample): smaller magnitudes
    std::vector<std::array<double, 9>> acc;  // acc[i]: over indices < i, per axis Σy', Σx·y', Σx²·y'
  };
  tangent_sums ts;
  // The fit's tangent is linear in the data sums (Σy, Σu·y, Σu²·y, u = frame − j): its weights
  // (the middle row of the inverse moment matrix) depend only on how many samples lie before (ml)
  // and after (mh) j, so they are solved once per encoder (tangent_reach <= 16). Zero when fewer
  // than two samples (no slope), a line fit for two, the quadratic fit from three on.
  std::array<std::array<std::array<double, 3>, 17>, 17> tangent_w{};
  void make_tangent_weights() {
    for (std::int64_t ml = 0; ml <= tangent_reach; ++ml)
      for (std::int64_t mh = 0; mh <= tangent_reach; ++mh) {
        auto& w = tangent_w[std::size_t(ml)][std::size_t(mh)];
        w = {0, 0, 0};
        double m[5] = {0, 0, 0, 0, 0};  // Σu^k, exact integers
        for (std::int64_t u = -ml; u <= mh; ++u) {
          double t = 1;
          for (double& x : m) {
            x += t;
            t *= double(u);
          }
        }
        if (m[0] < 2) continue;
        if (m[0] < 3) {
          const double det = m[0] * m[2] - m[1] * m[1];
          if (std::fabs(det) > 1e-12) w = {-m[1] / det, m[0] / det, 0.0};
          continue;
        }
        double a[4][4] = {{m[0], m[1], m[2], 0}, {m[1], m[2], m[3], 0}, {m[2], m[3], m[4], 0}, {0, 0, 0, 1}};
        double b[4][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};
        if (solve<3>(a, b)) w = {b[1][0], b[1][1], b[1][2]};  // row 1 of the inverse (symmetric)
      }
  }

  // The prefix sums over hist (when it ends right before s[0]) followed by s[0..m).
  void build_sums(const channel& c, const pending_sample* s, std::size_t m) {
    const bool with_hist = !c.hist.empty() && m > 0 && c.hist.back().frame + 1 == s[0].frame;
    const std::size_t hn = with_hist ? c.hist.size() : 0;
    const std::size_t n = hn + m;
    ts.n = std::int64_t(n);
    ts.acc.resize(n + 1);
    ts.acc[0].fill(0.0);
    if (n == 0) return;
    const pending_sample& first = hn ? c.hist[0] : s[0];
    ts.base = first.frame;
    ts.ref = first.p;
    for (std::size_t i = 0; i < n; ++i) {
      const vec3 y = (i < hn ? c.hist[i].p : s[i - hn].p) - ts.ref;
      const double x = double(i), x2 = x * x;
      const auto& p = ts.acc[i];
      auto& q = ts.acc[i + 1];
      for (int ax = 0; ax < 3; ++ax) {
        const double v = comp(y, ax);
        q[std::size_t(ax)] = p[std::size_t(ax)] + v;
        q[std::size_t(3 + ax)] = p[std::size_t(3 + ax)] + x * v;
        q[std::size_t(6 + ax)] = p[std::size_t(6 + ax)] + x2 * v;
      }
    }
  }

  vec3 tangent_at(std::int64_t j) const {
    const std::int64_t J = j - ts.base;
    if (J < 0 || J >= ts.n) return {0, 0, 0};
    const std::int64_t lo = std::max<std::int64_t>(0, J - tangent_reach);
    const std::int64_t hi = std::min<std::int64_t>(ts.n - 1, J + tangent_reach);
    const std::size_t ml = std::size_t(J - lo), mh = std::size_t(hi - J);
    if (hi - lo + 1 < 2) return {0, 0, 0};
    const auto& A = ts.acc[std::size_t(hi + 1)];
    const auto& B = ts.acc[std::size_t(lo)];
    const double Jd = double(J);
    double t0[3], t1[3], t2[3];
    for (std::size_t ax = 0; ax < 3; ++ax) {
      const double u0 = A[ax] - B[ax], u1 = A[3 + ax] - B[3 + ax], u2 = A[6 + ax] - B[6 + ax];
      t0[ax] = u0;
      t1[ax] = u1 - Jd * u0;
      t2[ax] = u2 - 2.0 * Jd * u1 + Jd * Jd * u0;
    }
    const auto& w = tangent_w[ml][mh];
    return {w[0] * t0[0] + w[1] * t1[0] + w[2] * t2[0], w[0] * t0[1] + w[1] * t1[1] + w[2] * t2[1],
            w[0] * t0[2] + w[1] * t1[2] + w[2] * t2[2]};
  }

  // ---- case A: extend a run from its last knot over samples s[0..dd) (frames last+1..) --------
  // The end knot's tangent is estimated honestly (local quadratic fit around it), its position is
  // the least-squares position given that tangent. On success `err` is the segment's worst error.
  bool fit_extend(const hermite_knot& a, const pending_sample* s, std::int64_t dd, grid3& P,
                  grid3& V, double& err) const {
    const std::size_t n = std::size_t(dd);
    const vec3 tv = tangent_at(a.frame + dd);
    grid3 cv{qtan(tv.x), qtan(tv.y), qtan(tv.z)};
    const hermite_knot vk = knot(0, {0, 0, 0}, cv);
    // Least squares of the end position P given the end tangent: minimise Σ_k (y_k − x_k)² over
    // the segment's samples, x_k = h00·Pa + h10·Va + h01·P + h11·Vb. With h00 + h01 = 1 this is
    // P = Pa + (Σ h01·(y − Pa) − Va·Σ h01·h10 − Vb·Σ h01·h11) / Σ h01²: the basis sums depend only on
    // dd (tabulated), so each sample costs one product per axis.
    const vec3 pa = a.position_mm, va = a.tangent_mm_per_frame, vb = vk.tangent_mm_per_frame;
    double sy[3] = {0, 0, 0};
    lsq_sums S;
    auto term = [&](const basis& h, const vec3& y) {
      sy[0] += h.h01 * (y.x - pa.x);
      sy[1] += h.h01 * (y.y - pa.y);
      sy[2] += h.h01 * (y.z - pa.z);
    };
    if (dd <= basis_cap) {
      const basis* row = &basis_of(0, dd);
      for (std::int64_t k = 1; k <= dd; ++k) term(row[k], s[k - 1].p);
      S = lsq_tab[std::size_t(dd)];
    } else {
      for (std::int64_t k = 1; k <= dd; ++k) {
        const basis h = basis_at(k, dd);
        term(h, s[k - 1].p);
        S.add(h);
      }
    }
    grid3 cp{qpos(pa.x + (sy[0] - S.s10 * va.x - S.s11 * vb.x) / S.s01),
             qpos(pa.y + (sy[1] - S.s10 * va.y - S.s11 * vb.y) / S.s01),
             qpos(pa.z + (sy[2] - S.s10 * va.z - S.s11 * vb.z) / S.s01)};
    if (verify(a, knot(a.frame + dd, cp, cv), s, n, err)) {
      P = cp;
      V = cv;
      return true;
    }
    if (dd == 1) {  // the sample itself, rounded: always within the bound (grid step < 2e/√3)
      const vec3& y = s[0].p;
      grid3 sp{qpos(y.x), qpos(y.y), qpos(y.z)};
      if (verify(a, knot(a.frame + 1, sp, cv), s, 1, err)) {
        P = sp;
        V = cv;
        return true;
      }
    }
    return false;
  }

  // ---- case B: a new run, knots at s[0] and s[dd] -------------------------------------------
  // Two or more frames: honest tangents at both ends. One frame: a small-ridge least-squares fit
  // of both knots, else both ends interpolated (always feasible). `err` as in fit_extend.
  bool fit_start(const pending_sample* s, std::int64_t dd, grid3& P0,
                 grid3& V0, grid3& P1, grid3& V1, double& err) const {
    const std::size_t n = std::size_t(dd) + 1;
    const vec3 y0 = s[0].p, y1 = s[dd].p;
    if (dd >= 2) {
      // Honest tangents at both ends, positions by least squares given them (2×2 per axis).
      const vec3 t0 = tangent_at(s[0].frame), t1 = tangent_at(s[0].frame + dd);
      grid3 v0{qtan(t0.x), qtan(t0.y), qtan(t0.z)}, v1{qtan(t1.x), qtan(t1.y), qtan(t1.z)};
      const hermite_knot k0 = knot(0, {0, 0, 0}, v0), k1 = knot(0, {0, 0, 0}, v1);
      double s00 = 0, s01 = 0, s11 = 0, r0[3] = {0, 0, 0}, r1[3] = {0, 0, 0};
      for (std::int64_t k = 0; k <= dd; ++k) {
        const basis h = basis_get(k, dd);
        s00 += h.h00 * h.h00;
        s01 += h.h00 * h.h01;
        s11 += h.h01 * h.h01;
        for (int ax = 0; ax < 3; ++ax) {
          const double r = comp(s[k].p, ax) - h.h10 * comp(k0.tangent_mm_per_frame, ax) - h.h11 * comp(k1.tangent_mm_per_frame, ax);
          r0[ax] += h.h00 * r;
          r1[ax] += h.h01 * r;
        }
      }
      const double det = s00 * s11 - s01 * s01;
      if (std::fabs(det) > 1e-300) {
        grid3 p0{}, p1{};
        for (std::size_t ax = 0; ax < 3; ++ax) {
          p0[ax] = qpos((s11 * r0[ax] - s01 * r1[ax]) / det);
          p1[ax] = qpos((s00 * r1[ax] - s01 * r0[ax]) / det);
        }
        if (verify(knot(s[0].frame, p0, v0), knot(s[0].frame + dd, p1, v1), s, n, err)) {
          P0 = p0; V0 = v0; P1 = p1; V1 = v1;
          return true;
        }
      }
      return false;
    }
    const vec3 chord = (1.0 / double(dd)) * (y1 - y0);
    const double d2 = double(dd) * double(dd);
    for (double lam : k_start_ridge) {
      const double l = lam * double(n);
      double a[4][4] = {}, b[4][3] = {};
      for (std::int64_t k = 0; k <= dd; ++k) {
        const basis h = basis_get(k, dd);
        const double col[4] = {h.h00, h.h10, h.h01, h.h11};
        for (int i = 0; i < 4; ++i) {
          for (int j = 0; j < 4; ++j) a[i][j] += col[i] * col[j];
          for (int ax = 0; ax < 3; ++ax) b[i][ax] += col[i] * comp(s[k].p, ax);
        }
      }
      const double w[4] = {l, l * d2, l, l * d2};
      for (int ax = 0; ax < 3; ++ax) {
        const double prior[4] = {comp(y0, ax), comp(chord, ax), comp(y1, ax), comp(chord, ax)};
        for (int i = 0; i < 4; ++i) b[i][ax] += w[i] * prior[i];
      }
      for (int i = 0; i < 4; ++i) a[i][i] += w[i];
      if (!solve<4>(a, b)) continue;
      grid3 p0{}, v0{}, p1{}, v1{};
      for (std::size_t ax = 0; ax < 3; ++ax) {
        p0[ax] = qpos(b[0][ax]);
        v0[ax] = qtan(b[1][ax]);
        p1[ax] = qpos(b[2][ax]);
        v1[ax] = qtan(b[3][ax]);
      }
      if (verify(knot(s[0].frame, p0, v0), knot(s[0].frame + dd, p1, v1), s, n, err)) {
        P0 = p0; V0 = v0; P1 = p1; V1 = v1;
        return true;
      }
    }
    // Interpolate both ends with the chord as tangent: always feasible for one frame.
    grid3 p0{qpos(y0.x), qpos(y0.y), qpos(y0.z)}, p1{qpos(y1.x), qpos(y1.y), qpos(y1.z)};
    grid3 v{qtan(chord.x), qtan(chord.y), qtan(chord.z)};
    if (verify(knot(s[0].frame, p0, v), knot(s[0].frame + dd, p1, v), s, n, err)) {
      P0 = p0; V0 = v; P1 = p1; V1 = v;
      return true;
    }
    return false;
  }

  // ---- commits --------------------------------------------------------------------------------
  void emit_start(channel& c, std::size_t index, std::int64_t frame, const grid3& p, const grid3& v) {
    if (c.gap_start <= frame - 1) batch_gaps.push_back({std::uint32_t(index), c.gap_start, frame - 1});
    c.events.push_back({event_kind::start, frame, p, v});
    c.st.in_run = true;
    c.st.has_last = true;
    c.st.last_frame = frame;
    c.st.p = p;
    c.st.v = v;
    c.st.anchor = p;
    c.last = knot(frame, p, v);
    ++stats.runs;
    ++stats.knots;
    ++batch_knots;
  }
  void emit_knot(channel& c, std::int64_t frame, const grid3& p, const grid3& v) {
    c.events.push_back({event_kind::knot, frame, p, v});
    c.st.last_frame = frame;
    c.st.p = p;
    c.st.v = v;
    if (grammar.dense_step) detail::follow_anchor(c.st);
    c.last = knot(frame, p, v);
    ++stats.knots;
    ++batch_knots;
  }
  void remember(channel& c, const pending_sample* s, std::size_t n) {
    c.hist.insert(c.hist.end(), s, s + n);
    const std::size_t keep = std::size_t(tangent_reach) + 1;
    if (c.hist.size() > keep) c.hist.erase(c.hist.begin(), c.hist.end() - std::ptrdiff_t(keep));
  }
  void emit_end(channel& c) {
    c.hist.clear();
    c.events.push_back({event_kind::end, c.st.last_frame, {}, {}});
    c.st.in_run = false;
    c.gap_start = c.st.last_frame + 1;
  }
  void note_error(double e) { stats.max_error_mm = std::max(stats.max_error_mm, e); }
  void note_latency(std::int64_t sample_frame) {
    const auto lat = std::uint32_t(std::max<std::int64_t>(0, batch_now - sample_frame));
    stats.max_latency_frames = std::max(stats.max_latency_frames, lat);
  }

  // Largest d in [1, avail] for which fit_extend succeeds (bisection; d = 1 always fits).
  std::int64_t longest(const hermite_knot& a, const pending_sample* s, std::int64_t avail, grid3& bp, grid3& bv,
                       double& berr) const {
    grid3 P{}, V{};
    double err = 0;
    if (fit_extend(a, s, avail, P, V, err)) {
      bp = P;
      bv = V;
      berr = err;
      return avail;
    }
    std::int64_t lo = 0, hi = avail;
    while (hi - lo > 1) {
      const std::int64_t mid = lo + (hi - lo) / 2;
      if (fit_extend(a, s, mid, P, V, err)) {
        lo = mid;
        bp = P;
        bv = V;
        berr = err;
      } else {
        hi = mid;
      }
    }
    if (lo == 0) {
      const bool ok = fit_extend(a, s, 1, bp, bv, berr);
      (void)ok;  // one frame always fits (grid step < 2·bound/√3)
      lo = 1;
    }
    return lo;
  }

  // Version 3. A knot one frame after the last reproduces its sample whatever its tangent
  // (hermite_eval gives the knot's position at s = 1), so there the tangent is free. Where the
  // motion is not modelled (noise above the bound, or a bound below the noise) every knot is such a
  // knot, and an honest tangent of noise costs as many bits as the position and predicts the next
  // knot no better. So of three tangents, the honest one, the predicted one (nothing to code) and
  // zero (the next knot is then predicted by this one's position), take the one whose next segment
  // reaches furthest over s[1..avail), and of those the cheapest by a bit-count proxy: this
  // tangent's residual, plus the next knot's position residual when that knot is again one frame on.
  // (Tried, with the version 2 grammar: zero whenever the next knot is one frame on, 3 % smaller on white noise and 9 %
  // larger on the corpus at 0.1 mm, where a bound below the markers' noise makes knots dense on real
  // motion; docs/notes/codec-measurements.md.)
  // The chosen tangent's next segment (what extend's next step would compute again): its reach
  // and end knot, for the samples after s[0].
  struct next_segment {
    bool valid = false;
    std::int64_t reach = 0;
    grid3 p{}, v{};
    double err = 0;
  };
  void choose_free_tangent(const channel& c, const pending_sample* s, std::int64_t avail, const grid3& p,
                           grid3& v, next_segment& next) const {
    next.valid = false;
    if (avail < 2) return;  // nothing to look ahead at: keep the honest tangent
    auto bits = [](std::int64_t x) {
      const auto u = std::uint64_t(detail::abs64(x));
      return 2 * (u == 0 ? 0 : 64 - __builtin_clzll(u)) + 1;
    };
    const grid3 cands[3] = {v, c.st.v, grid3{0, 0, 0}};
    std::int64_t best_reach = -1;
    int best_cost = 0;
    std::size_t pick = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      if ((i >= 1 && cands[i] == cands[0]) || (i == 2 && cands[2] == cands[1])) continue;
      const grid3& cv = cands[i];
      grid3 np{}, nv{};
      double e = 0;
      const std::int64_t reach = longest(knot(c.st.last_frame + 1, p, cv), s + 1, avail - 1, np, nv, e);
      // The next knot, one frame on, is predicted by this one's tangent or by the anchor (the
      // grammar takes the shorter): the anchor's prediction does not depend on the tangent.
      int own = 0, lin = 0, anc = 0;
      for (std::size_t a = 0; a < 3; ++a) {
        own += bits(cv[a] - c.st.v[a]);
        lin += bits(np[a] - (p[a] + divisor(cv[a])));
        anc += bits(np[a] - (c.st.anchor[a] + ((p[a] - c.st.anchor[a]) >> detail::k_anchor_shift)));
      }
      const int cost = own + (reach == 1 ? std::min(lin, anc) : 0);
      if (reach > best_reach || (reach == best_reach && cost < best_cost)) {
        best_reach = reach;
        best_cost = cost;
        pick = i;
        next = next_segment{true, reach, np, nv, e};
      }
    }
    v = cands[pick];
  }

  // Extend the run over s[0..m) until its last knot reaches `target`; returns samples consumed.
  std::size_t extend(channel& c, const pending_sample* s, std::size_t m, std::int64_t target) {
    std::size_t used = 0;
    if (c.st.last_frame < target && m > 0) build_sums(c, s, m);  // hist + s: the run's samples
    next_segment next;  // found by the previous step's free-tangent choice
    while (c.st.last_frame < target && used < m) {
      const std::int64_t avail = std::int64_t(m - used);
      grid3 bp{}, bv{};
      double err = 0;
      std::int64_t best = 0;
      if (next.valid) {
        best = next.reach;
        bp = next.p;
        bv = next.v;
        err = next.err;
      } else {
        best = longest(c.last, s + used, avail, bp, bv, err);
      }
      next.valid = false;
      if (best == 1 && grammar.dense_step) choose_free_tangent(c, s + used, avail, bp, bv, next);
      note_latency(s[used].frame);
      note_error(err);
      emit_knot(c, c.st.last_frame + best, bp, bv);
      remember(c, s + used, std::size_t(best));
      used += std::size_t(best);
    }
    return used;
  }

  // Start a run at s[0] over s[0..m); returns samples consumed (>= 1).
  std::size_t start_run(channel& c, std::size_t index, const pending_sample* s, std::size_t m) {
    note_latency(s[0].frame);
    if (m == 1) {
      const vec3& y = s[0].p;
      const grid3 p{qpos(y.x), qpos(y.y), qpos(y.z)};
      emit_start(c, index, s[0].frame, p, {0, 0, 0});
      note_error(distance(c.last.position_mm, y));  // what the decoder gives for a one-knot run
      remember(c, s, 1);
      return 1;
    }
    grid3 p0{}, v0{}, p1{}, v1{};
    std::int64_t best = 0;
    double err = 0;
    const std::int64_t avail = std::int64_t(m) - 1;
    build_sums(c, s, m);
    if (fit_start(s, avail, p0, v0, p1, v1, err)) {
      best = avail;
    } else {
      std::int64_t lo = 0, hi = avail;
      grid3 a0{}, b0{}, a1{}, b1{};
      double e = 0;
      while (hi - lo > 1) {
        const std::int64_t mid = lo + (hi - lo) / 2;
        if (fit_start(s, mid, a0, b0, a1, b1, e)) {
          lo = mid;
          err = e;
          p0 = a0; v0 = b0; p1 = a1; v1 = b1;
        } else {
          hi = mid;
        }
      }
      if (lo == 0) {
        const bool ok = fit_start(s, 1, p0, v0, p1, v1, err);
        (void)ok;
        lo = 1;
      }
      best = lo;
    }
    note_error(err);
    emit_start(c, index, s[0].frame, p0, v0);
    emit_knot(c, s[0].frame + best, p1, v1);
    remember(c, s, std::size_t(best) + 1);
    return std::size_t(best) + 1;
  }

  // Commit what the latency bound requires of one channel at boundary `now`; `must` is the last
  // frame that has to be covered in this batch (everything when final); a run whose first sample
  // is at or before `start_by` is started.
  void process(channel& c, std::size_t index, std::int64_t now, std::int64_t must, std::int64_t start_by,
               bool final) {
    auto& pend = c.pending;
    std::size_t i = 0;
    for (;;) {
      if (c.st.in_run) {
        std::size_t j = i;
        while (j < pend.size() && pend[j].frame == c.st.last_frame + 1 + std::int64_t(j - i)) ++j;
        const std::int64_t run_last = j > i ? pend[j - 1].frame : c.st.last_frame;
        const bool open = !final && j == pend.size() && run_last == now;
        if (open) {
          i += extend(c, pend.data() + i, j - i, must);
          break;
        }
        i += extend(c, pend.data() + i, j - i, run_last);
        emit_end(c);
        continue;
      }
      if (i == pend.size()) break;
      std::size_t j = i + 1;
      while (j < pend.size() && pend[j].frame == pend[i].frame + std::int64_t(j - i)) ++j;
      const bool open = !final && j == pend.size() && pend[j - 1].frame == now;
      if (open && pend[i].frame > start_by) break;
      i += start_run(c, index, pend.data() + i, j - i);
    }
    pend.erase(pend.begin(), pend.begin() + std::ptrdiff_t(i));
  }

  void emit_batch(std::int64_t now, bool final, std::vector<batch>& out) {
    batch_now = now;
    const std::int64_t must = final ? now : now + batch_len - latency - 1;
    batch_knots = 0;
    batch_gaps.clear();
    if (reset_next)  // the models and anchors restart with this batch (mirrored at its coding)
      for (auto& c : ch) c.st.anchor = c.st.p;
    // Batches shorter than the latency: a channel only has to commit every `latency` frames, and
    // channels whose segments fill the window would all do so on the same batch (they started
    // together), making that batch's work the whole window's. So each channel also has a turn,
    // one batch in `phases`, staggered by channel: it then starts a pending run and commits up to
    // half a window back (keeping the rest as look-ahead). The work is spread over the batches.
    const std::int64_t phases = std::max<std::int64_t>(1, latency / batch_len);
    for (std::size_t k = 0; k < ch.size(); ++k) {
      const bool turn = phases > 1 && (batch_count + k) % std::uint64_t(phases) == 0;
      if (turn) process(ch[k], k, now, std::max(must, now - latency / 2), now, final);
      else process(ch[k], k, now, must, must, final);
    }
    ++batch_count;
    if (final) {
      for (std::size_t k = 0; k < ch.size(); ++k)
        if (!ch[k].st.in_run && ch[k].gap_start <= now)
          batch_gaps.push_back({std::uint32_t(k), ch[k].gap_start, now});
    }
    batch b;
    b.first_frame = batch_first;
    b.last_frame = now;
    b.resets_models = reset_next;
    b.knots = batch_knots;
    b.gaps = std::move(batch_gaps);
    batch_gaps = {};
    auto& pl = b.payload;
    detail::put_varint(pl, std::uint64_t(batch_first - decoder_expected));
    detail::put_varint(pl, (std::uint64_t(now - batch_first + 1) << 1) | (reset_next ? 1u : 0u));
    if (reset_next) {
      models = detail::models{};
      for (auto& c : ch) c.coded.anchor = c.coded.p;
    }
    detail::rc_encoder rc(pl);
    rc.set_start(pl.size());
    for (auto& c : ch) {
      detail::code_channel(rc, models, grammar, c.coded, batch_first, now, divisor, c.events, c.events.size());
      c.events.clear();
    }
    rc.finish();
    stats.payload_bytes += pl.size();
    ++stats.batches;
    out.push_back(std::move(b));
    reset_next = false;
    decoder_expected = now + 1;
    batch_first = now + 1;
  }
};


stream_encoder::stream_encoder(std::unique_ptr<impl> p) : impl_(std::move(p)) {}
stream_encoder::stream_encoder(stream_encoder&&) noexcept = default;
stream_encoder& stream_encoder::operator=(stream_encoder&&) noexcept = default;
stream_encoder::~stream_encoder() = default;

result<stream_encoder> stream_encoder::create(const encoder_config& cfg) {
  if (!(std::isfinite(cfg.rate_hz) && cfg.rate_hz > 0)) return make_error("rate must be positive");
  if (cfg.max_latency.count() < 0) return make_error("latency must not be negative");
  auto p = std::make_unique<impl>();
  const double lat_frames = double(cfg.max_latency.count()) * cfg.rate_hz / 1e6;
  if (!(lat_frames <= 65535.0)) return make_error("latency too long for this rate");
  p->latency = std::int64_t(std::floor(lat_frames + 1e-9));
  std::int64_t b = cfg.batch_frames == 0 ? p->latency : std::int64_t(cfg.batch_frames);
  b = std::clamp<std::int64_t>(b, 1, std::max<std::int64_t>(1, p->latency));
  p->batch_len = b;
  codec_descriptor& d = p->d;
  d.version = cfg.codec_version;
  d.error_bound_mm = cfg.error_bound_mm;
  d.position_step_mm = cfg.error_bound_mm * k_position_step_factor;
  // Latency frames, but at most the frames of k_tangent_divisor_window_s (in double first: the
  // rate may be huge; the latency is at most 65535 frames).
  const double window_frames = std::floor(k_tangent_divisor_window_s * cfg.rate_hz + 1e-9);
  const auto divisor_frames = std::clamp<std::int64_t>(
      std::int64_t(std::min(double(p->latency), window_frames)), 1, k_tangent_divisor_latency_cap);
  d.tangent_divisor = std::uint32_t(std::clamp<std::int64_t>(
      std::int64_t(std::llround(k_tangent_divisor_per_frame * double(divisor_frames))), 1, 65536));
  d.rate_hz = cfg.rate_hz;
  d.channel_count = cfg.channel_count;
  d.max_latency_frames = std::uint32_t(p->latency);
  d.batch_frames = std::uint32_t(b);
  d.first_frame_number = cfg.first_frame_number;
  if (auto v = validate(d); !v) return v.err();
  p->bound = d.error_bound_mm;
  // bound_sq: the largest double whose sqrt does not exceed the bound.
  double t2 = p->bound * p->bound;
  while (t2 > 0 && std::sqrt(t2) > p->bound) t2 = std::nextafter(t2, 0.0);
  while (std::sqrt(std::nextafter(t2, std::numeric_limits<double>::infinity())) <= p->bound)
    t2 = std::nextafter(t2, std::numeric_limits<double>::infinity());
  p->bound_sq = t2;
  p->basis_cap = std::min<std::int64_t>(p->latency + 2, 256);
  p->basis_tab.reserve(std::size_t((p->basis_cap + 1) * (p->basis_cap + 2) / 2));
  for (std::int64_t dd = 0; dd <= p->basis_cap; ++dd)
    for (std::int64_t k = 0; k <= dd; ++k) p->basis_tab.push_back(dd == 0 ? basis{1, 0, 0, 0} : basis_at(k, dd));
  p->lsq_tab.assign(std::size_t(p->basis_cap + 1), {});
  for (std::int64_t dd = 1; dd <= p->basis_cap; ++dd)
    for (std::int64_t k = 1; k <= dd; ++k) p->lsq_tab[std::size_t(dd)].add(p->basis_of(k, dd));
  p->qp = d.position_step_mm;
  p->qv = d.tangent_step();
  p->divisor = detail::round_divider(d.tangent_divisor);
  p->grammar = detail::grammar_options::of(d.version);
  p->tangent_reach = std::clamp<std::int64_t>(
      std::llround(std::min(k_tangent_reach_per_latency * double(p->latency), k_tangent_reach_s * cfg.rate_hz)), 2, 16);
  p->make_tangent_weights();
  p->ch.resize(cfg.channel_count);
  return stream_encoder(std::move(p));
}

const codec_descriptor& stream_encoder::descriptor() const { return impl_->d; }
const encoder_stats& stream_encoder::stats() const { return impl_->stats; }

result<void> stream_encoder::push(std::int64_t frame_index, std::span<const vec3> positions_mm,
                                  std::span<const std::uint8_t> valid, std::vector<batch>& out) {
  impl& m = *impl_;
  if (positions_mm.size() != m.ch.size() || valid.size() != m.ch.size())
    return make_error("frame has " + std::to_string(positions_mm.size()) + " markers, stream has " +
                      std::to_string(m.ch.size()));
  if (frame_index < 0) return make_error("negative frame index");
  if (m.started && frame_index < m.next_frame) return make_error("frame index did not increase");
  if (frame_index > (std::int64_t(1) << 52)) return make_error("frame index too large");
  if (!m.started) {
    m.started = true;
    m.batch_first = frame_index;
    for (auto& c : m.ch) c.gap_start = frame_index;
  } else if (frame_index > m.next_frame) {
    // Skipped frames: every marker was missing. Close the batch collected so far right away.
    if (m.batch_first <= m.next_frame - 1) m.emit_batch(m.next_frame - 1, false, out);
    m.stats.frames += std::uint64_t(frame_index - m.next_frame);
    m.batch_first = frame_index;
  }
  const double lim = double(detail::k_max_position_units) * m.qp;
  for (std::size_t k = 0; k < m.ch.size(); ++k) {
    if (!valid[k]) continue;
    const vec3& p = positions_mm[k];
    if (!p.finite()) continue;
    if (!(std::fabs(p.x) < lim && std::fabs(p.y) < lim && std::fabs(p.z) < lim)) {
      ++m.stats.out_of_range;
      continue;
    }
    m.ch[k].pending.push_back({frame_index, p});
    ++m.stats.valid_samples;
  }
  ++m.stats.frames;
  m.next_frame = frame_index + 1;
  if (frame_index - m.batch_first + 1 >= m.batch_len) m.emit_batch(frame_index, false, out);
  return {};
}

result<void> stream_encoder::push(const frame& f, std::vector<batch>& out) {
  std::vector<std::uint8_t> valid(f.positions_mm.size());
  if (f.status.size() != f.positions_mm.size()) return make_error("frame status/positions size mismatch");
  for (std::size_t k = 0; k < valid.size(); ++k) valid[k] = f.valid(k) ? 1 : 0;
  if (f.counter > (std::uint64_t(1) << 52)) return make_error("frame counter too large");
  return push(std::int64_t(f.counter), f.positions_mm, valid, out);
}

void stream_encoder::finish(std::vector<batch>& out) {
  impl& m = *impl_;
  if (!m.started) return;
  if (m.batch_first <= m.next_frame - 1) m.emit_batch(m.next_frame - 1, true, out);
  else {
    // Nothing pending in a new batch, but runs may still be open: close them in an empty batch.
    bool open = false;
    for (auto& c : m.ch) open = open || c.st.in_run || !c.pending.empty();
    if (open) {
      m.batch_first = m.next_frame - 1 + 1;
      m.emit_batch(m.next_frame - 1, true, out);
    }
  }
}

std::vector<std::uint8_t> stream_encoder::sync_state() {
  impl& m = *impl_;
  std::vector<std::uint8_t> out;
  out.push_back(m.d.version);
  detail::put_varint(out, std::uint64_t(m.decoder_expected));
  detail::put_varint(out, m.ch.size());
  for (auto& c : m.ch) detail::write_channel_state(out, c.coded, m.decoder_expected);
  m.reset_next = true;
  return out;
}

}  // namespace knotstream::codec
