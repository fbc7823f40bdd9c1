#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

namespace knotstream::bench {
namespace {

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

const char* const k_colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"};

// A plot area inside an SVG: maps data to pixels.
struct frame_box {
  double x0, y0, w, h;  // pixels: left, top, width, height
};

std::string axis_box(const frame_box& b) {
  return "<rect x='" + fmt("%.1f", b.x0) + "' y='" + fmt("%.1f", b.y0) + "' width='" +
         fmt("%.1f", b.w) + "' height='" + fmt("%.1f", b.h) + "' fill='none' stroke='#444'/>\n";
}

std::string text(double x, double y, const std::string& s, const char* anchor = "middle",
                 int size = 11) {
  return "<text x='" + fmt("%.1f", x) + "' y='" + fmt("%.1f", y) + "' font-size='" +
         std::to_string(size) + "' text-anchor='" + anchor + "' font-family='sans-serif'>" +
         escape(s) + "</text>\n";
}

std::string line(double x1, double y1, double x2, double y2, const char* color,
                 const char* extra = "") {
  return "<line x1='" + fmt("%.1f", x1) + "' y1='" + fmt("%.1f", y1) + "' x2='" + fmt("%.1f", x2) +
         "' y2='" + fmt("%.1f", y2) + "' stroke='" + color + "' " + extra + "/>\n";
}

std::string label_of(double us) {
  if (us >= 1e6) return fmt("%g s", us / 1e6);
  if (us >= 1e3) return fmt("%g ms", us / 1e3);
  return fmt("%g us", us);
}

}  // namespace

distribution summarize(std::vector<double> v) {
  distribution d;
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const auto k = static_cast<std::size_t>(std::ceil(q * double(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  d.count = v.size();
  d.p50 = rank(0.5);
  d.p99 = rank(0.99);
  d.p999 = rank(0.999);
  d.max = v.back();
  d.mean = std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
  return d;
}

nlohmann::json to_json(const distribution& d) {
  return {{"count", d.count}, {"p50", d.p50}, {"p99", d.p99},
          {"p99_9", d.p999},  {"max", d.max}, {"mean", d.mean}};
}

double log_histogram::edge(std::size_t i) const {
  return lo * std::pow(10.0, double(i) / per_decade);
}

log_histogram make_log_histogram(const std::vector<double>& values, double lo, double hi,
                                 int per_decade) {
  log_histogram h;
  h.lo = lo;
  h.per_decade = per_decade;
  const auto bins = static_cast<std::size_t>(std::ceil(std::log10(hi / lo) * per_decade));
  h.counts.assign(std::max<std::size_t>(1, bins), 0);
  for (double v : values) {
    const double x = v <= lo ? 0.0 : std::floor(std::log10(v / lo) * per_decade);
    const auto i = static_cast<std::size_t>(std::clamp(x, 0.0, double(h.counts.size() - 1)));
    ++h.counts[i];
  }
  return h;
}

nlohmann::json to_json(const log_histogram& h) {
  nlohmann::json edges = nlohmann::json::array();
  for (std::size_t i = 0; i <= h.counts.size(); ++i) edges.push_back(h.edge(i));
  return {{"edges", edges}, {"counts", h.counts}};
}

std::string histogram_svg(const std::string& title, const std::string& unit,
                          const std::vector<histogram_series>& series,
                          const std::vector<std::pair<double, std::string>>& marks) {
  const double W = 760, H = 420;
  const frame_box b{70, 40, 660, 320};
  std::string s = "<svg xmlns='http://www.w3.org/2000/svg' width='" + fmt("%.0f", W) +
                  "' height='" + fmt("%.0f", H) + "' viewBox='0 0 " + fmt("%.0f", W) + " " +
                  fmt("%.0f", H) + "'>\n<rect width='100%' height='100%' fill='white'/>\n";
  s += text(W / 2, 22, title, "middle", 14);
  if (series.empty() || series.front().histogram == nullptr) return s + "</svg>\n";
  const log_histogram& h0 = *series.front().histogram;
  const double xlo = std::log10(h0.edge(0)), xhi = std::log10(h0.edge(h0.counts.size()));
  const auto px = [&](double v) { return b.x0 + (std::log10(v) - xlo) / (xhi - xlo) * b.w; };
  double ymax = 0;
  for (const auto& se : series) {
    const double total = double(std::accumulate(se.histogram->counts.begin(),
                                                se.histogram->counts.end(), std::uint64_t(0)));
    for (auto c : se.histogram->counts) ymax = std::max(ymax, total > 0 ? double(c) / total : 0.0);
  }
  ymax = ymax <= 0 ? 1 : ymax * 1.1;
  const auto py = [&](double f) { return b.y0 + b.h - f / ymax * b.h; };
  s += axis_box(b);
  for (double d = std::ceil(xlo); d <= xhi + 1e-9; d += 1) {
    const double v = std::pow(10.0, d);
    s += line(px(v), b.y0, px(v), b.y0 + b.h, "#ddd");
    s += text(px(v), b.y0 + b.h + 16, label_of(v));
  }
  for (int k = 0; k <= 4; ++k) {
    const double f = ymax * k / 4;
    s += line(b.x0 - 4, py(f), b.x0, py(f), "#444");
    s += text(b.x0 - 6, py(f) + 4, fmt("%.0f%%", 100 * f), "end");
  }
  s += text(b.x0 + b.w / 2, H - 28, unit + " (logarithmic)");
  s += "<text transform='translate(18," + fmt("%.1f", b.y0 + b.h / 2) +
       ") rotate(-90)' font-size='11' text-anchor='middle' font-family='sans-serif'>share of "
       "observations per bin</text>\n";
  for (const auto& [x, name] : marks) {
    s += line(px(x), b.y0, px(x), b.y0 + b.h, "#888", "stroke-dasharray='4 3'");
    s += text(px(x) + 3, b.y0 + 12, name, "start", 10);
  }
  for (std::size_t si = 0; si < series.size(); ++si) {
    const auto& hs = *series[si].histogram;
    const double total =
        double(std::accumulate(hs.counts.begin(), hs.counts.end(), std::uint64_t(0)));
    std::string pts;
    for (std::size_t i = 0; i < hs.counts.size(); ++i) {
      const double f = total > 0 ? double(hs.counts[i]) / total : 0.0;
      pts += fmt("%.1f,", px(hs.edge(i))) + fmt("%.1f ", py(f)) + fmt("%.1f,", px(hs.edge(i + 1))) +
             fmt("%.1f ", py(f));
    }
    const char* color = k_colors[si % 5];
    s += "<polyline fill='none' stroke='" + std::string(color) + "' stroke-width='1.5' points='" +
         pts + "'/>\n";
    s += line(b.x0 + b.w - 200, b.y0 + 16 + 16 * double(si), b.x0 + b.w - 180,
              b.y0 + 16 + 16 * double(si), color, "stroke-width='3'");
    s += text(b.x0 + b.w - 175, b.y0 + 20 + 16 * double(si),
              series[si].name + " (n=" + fmt("%.0f", total) + ")", "start", 11);
  }
  return s + "</svg>\n";
}

std::string resources_svg(const std::string& title, const std::vector<proc_sample>& samples,
                          double w0, double w1) {
  const double W = 760, H = 520;
  std::string s = "<svg xmlns='http://www.w3.org/2000/svg' width='" + fmt("%.0f", W) +
                  "' height='" + fmt("%.0f", H) + "' viewBox='0 0 " + fmt("%.0f", W) + " " +
                  fmt("%.0f", H) + "'>\n<rect width='100%' height='100%' fill='white'/>\n";
  s += text(W / 2, 22, title, "middle", 14);
  if (samples.size() < 2) return s + "</svg>\n";
  const double t0 = samples.front().t_s, t1 = std::max(samples.back().t_s, t0 + 1e-3);
  // CPU per interval, % of one core.
  std::vector<std::pair<double, double>> cpu, rss;
  for (std::size_t i = 1; i < samples.size(); ++i) {
    const double dt = samples[i].t_s - samples[i - 1].t_s;
    const double dc = samples[i].cpu_user_s + samples[i].cpu_sys_s - samples[i - 1].cpu_user_s -
                      samples[i - 1].cpu_sys_s;
    if (dt > 0) cpu.emplace_back(samples[i].t_s, 100.0 * dc / dt);
  }
  for (const auto& p : samples) rss.emplace_back(p.t_s, double(p.rss_kib) / 1024.0);
  const auto panel = [&](const frame_box& b, const std::vector<std::pair<double, double>>& pts,
                         const std::string& ylabel, const char* color, bool steps) {
    double ymax = 0;
    for (const auto& p : pts) ymax = std::max(ymax, p.second);
    ymax = ymax <= 0 ? 1 : ymax * 1.15;
    const auto px = [&](double t) { return b.x0 + (t - t0) / (t1 - t0) * b.w; };
    const auto py = [&](double v) { return b.y0 + b.h - v / ymax * b.h; };
    std::string o = "<rect x='" + fmt("%.1f", px(w0)) + "' y='" + fmt("%.1f", b.y0) + "' width='" +
                    fmt("%.1f", std::max(0.0, px(w1) - px(w0))) + "' height='" + fmt("%.1f", b.h) +
                    "' fill='#eef4ff'/>\n";
    o += axis_box(b);
    for (int k = 0; k <= 4; ++k) {
      const double v = ymax * k / 4;
      o += line(b.x0 - 4, py(v), b.x0, py(v), "#444");
      o += text(b.x0 - 6, py(v) + 4, fmt(ymax < 10 ? "%.1f" : "%.0f", v), "end");
    }
    const double step = std::max(1.0, std::pow(10.0, std::floor(std::log10(t1 - t0))) / 2);
    for (double t = std::ceil(t0 / step) * step; t <= t1; t += step)
      o += text(px(t), b.y0 + b.h + 14, fmt("%g", t));
    o += text(b.x0 + b.w / 2, b.y0 - 6, ylabel, "middle", 12);
    std::string p;
    double prev_t = t0;
    for (const auto& [t, v] : pts) {
      if (steps) p += fmt("%.1f,", px(prev_t)) + fmt("%.1f ", py(v));
      p += fmt("%.1f,", px(t)) + fmt("%.1f ", py(v));
      prev_t = t;
    }
    o += "<polyline fill='none' stroke='" + std::string(color) + "' stroke-width='1.5' points='" +
         p + "'/>\n";
    return o;
  };
  s += panel({70, 60, 660, 170}, rss, "daemon resident memory (VmRSS), MiB", k_colors[0], false);
  s += panel({70, 290, 660, 170}, cpu, "daemon CPU (user+sys), % of one core per sample interval",
             k_colors[1], true);
  s += text(70 + 330, H - 20, "seconds since the daemon started (shaded: measurement window)");
  return s + "</svg>\n";
}

}  // namespace knotstream::bench
