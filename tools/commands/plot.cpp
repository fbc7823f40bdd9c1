// `knotstream plot IN --marker LABEL --err 0.5cm -o fig.svg`: the paper's Figure 2 for one marker:
// original samples, knots and the reconstructed curve, one panel per axis against time, with
// ticks on both axes and the marker's gaps shaded. The SVG is written directly (no plotting
// library).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/core/units.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace {

using namespace knotstream;

struct plot_args {
  std::string input, marker, err = "0.5cm", latency = "100ms", output, mode = "stream";
};

double axis_of(const vec3& v, int a) { return a == 0 ? v.x : a == 1 ? v.y : v.z; }

// Tick positions over [lo, hi]: multiples of 1, 2 or 5 times a power of ten, the step nearest
// (by ratio) to the one that gives `count` of them.
std::vector<double> ticks(double lo, double hi, int count) {
  const double raw = (hi - lo) / count;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (const double m : {2.0, 5.0, 10.0})
    if (std::abs(std::log(m * mag / raw)) < std::abs(std::log(step / raw))) step = m * mag;
  std::vector<double> out;
  for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push_back(std::abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

void run_plot(const plot_args& a) {
  const auto bound = parse_length_mm(a.err);
  if (!bound) throw tools::command_error("--err: " + bound.err().message, exit_code::usage);
  if (!(*bound > 0)) throw tools::command_error("--err must be positive", exit_code::usage);
  const double mm = *bound;
  const auto latency = parse_duration(a.latency);
  if (!latency) throw tools::command_error("--max-latency: " + latency.err().message, exit_code::usage);
  const auto t = std::make_unique<trajectory>(tools::load_input(a.input));
  tools::print_reader_warnings(a.input, t->warnings);
  const auto it = std::find(t->labels.begin(), t->labels.end(), a.marker);
  if (it == t->labels.end()) {
    std::string known;
    for (const auto& l : t->labels) known += (known.empty() ? "" : ", ") + l;
    throw tools::command_error("no marker labelled '" + a.marker + "' in " + a.input + "; its markers: " + known,
                               exit_code::usage);
  }
  const std::size_t m = std::size_t(it - t->labels.begin());
  const double rate = t->rate_hz > 0 ? t->rate_hz : 1.0;
  // A model output is plotted in its own unit, with its kind's default bound (what compress
  // holds it to), not with --err, which is a length.
  const std::string unit = t->unit(m);
  double bound_value = mm;
  if (const quantity* q = session::model_output_bounds{}.of(t->kind(m))) {
    const auto b = in_unit(*q, unit);
    if (!b) {
      throw tools::command_error("marker '" + a.marker + "' is a model output in '" + unit +
                                     "', which its kind's bound does not convert to",
                                 exit_code::usage);
    }
    bound_value = *b;
  }

  // Curve points (time s, position) per run, and knots (time s, position).
  std::vector<std::vector<std::pair<double, vec3>>> curves;
  std::vector<std::pair<double, vec3>> knots;
  // Every mode through its file format and the decoder: the knots and curve a reader gets.
  codec::compress_options o;
  o.config.error_bound_mm = bound_value;
  o.config.max_latency = *latency;
  if (a.mode == "offline") o.mode = codec::compress_mode::offline;
  else if (a.mode == "sync") o.mode = codec::compress_mode::sync;
  else if (a.mode != "stream") throw tools::command_error("--mode must be stream, offline or sync", exit_code::usage);
  auto s = codec::compress_trajectory(*t, o);
  if (!s) throw tools::command_error(s.err().describe());
  auto dec = codec::knot_decoder::create(s->descriptor);
  if (!dec) throw tools::command_error(dec.err().describe());
  for (const auto& r : s->records)
    if (r.type == codec::stream_record::kind::batch) {
      if (auto k = dec->decode_batch(r.bytes); !k) throw tools::command_error(k.err().describe());
    }
  for (const auto& run : dec->runs(m)) {
    curves.emplace_back();
    const double f0 = double(run.knots.front().frame), f1 = double(run.knots.back().frame);
    for (double f = f0; f <= f1 + 1e-9; f += 0.25)
      if (auto p = dec->evaluate(m, std::min(f, f1))) curves.back().push_back({f / rate, *p});
    for (const auto& k : run.knots) knots.push_back({double(k.frame) / rate, k.position_mm});
  }

  const double W = 900, H = 220, left = 70, right = 20, top = 44, gap = 44;
  const double total_h = top + 3 * (H + gap);
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' font-family='sans-serif' font-size='12'>\n"
      "<rect width='100%' height='100%' fill='white'/>\n"
      "<text x='{}' y='18' font-size='14'>{} — {} {}, ErrLim {:g} {}, {} mode: {} knots</text>\n",
      W, total_h, left, a.input, t->kind(m) == channel_kind::marker ? "marker" : to_string(t->kind(m)), a.marker,
      bound_value, unit, a.mode, knots.size());
  const double t_max = std::max(1e-9, double(t->frames) / rate);
  for (int ax = 0; ax < 3; ++ax) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t f = 0; f < t->frames; ++f)
      if (t->is_valid(f, m) && t->at(f, m).finite()) {
        lo = std::min(lo, axis_of(t->at(f, m), ax));
        hi = std::max(hi, axis_of(t->at(f, m), ax));
      }
    if (!(hi >= lo)) lo = 0, hi = 1;
    if (hi - lo < 1e-9) hi = lo + 1;
    const double y0 = top + ax * (H + gap);
    auto X = [&](double ts) { return left + (W - left - right) * ts / t_max; };
    auto Y = [&](double v) { return y0 + H - H * (v - lo) / (hi - lo); };
    // Gaps first (under everything): each run of frames where the marker is missing, shaded.
    for (std::size_t f = 0; f < t->frames;) {
      if (t->is_valid(f, m) && t->at(f, m).finite()) {
        ++f;
        continue;
      }
      std::size_t e = f;
      while (e < t->frames && !(t->is_valid(e, m) && t->at(e, m).finite())) ++e;
      svg += fmt::format("<rect class='gap' x='{:.2f}' y='{}' width='{:.2f}' height='{}' fill='#f6dcc0'/>\n",
                         X(double(f) / rate), y0, std::max(1.0, X(double(e) / rate) - X(double(f) / rate)), H);
      f = e;
    }
    svg += fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='none' stroke='#888'/>\n", left, y0, W - left - right, H);
    svg += fmt::format("<text x='8' y='{}'>{} ({})</text>\n", y0 - 6, "xyz"[ax], unit);
    for (const double v : ticks(lo, hi, 5)) {
      svg += fmt::format("<line x1='{}' y1='{:.2f}' x2='{}' y2='{:.2f}' stroke='#ddd'/>"
                         "<text class='ytick' x='{}' y='{:.2f}' text-anchor='end'>{:g}</text>\n",
                         left, Y(v), W - right, Y(v), left - 4, Y(v) + 4, v);
    }
    for (const double ts : ticks(0, t_max, 8)) {
      svg += fmt::format("<line x1='{:.2f}' y1='{}' x2='{:.2f}' y2='{}' stroke='#888'/>"
                         "<text class='xtick' x='{:.2f}' y='{}' text-anchor='middle'>{:g}</text>\n",
                         X(ts), y0 + H, X(ts), y0 + H + 5, X(ts), y0 + H + 17, ts);
    }
    for (std::size_t f = 0; f < t->frames; ++f)
      if (t->is_valid(f, m) && t->at(f, m).finite())
        svg += fmt::format("<circle cx='{:.2f}' cy='{:.2f}' r='1.6' fill='#999'/>\n", X(double(f) / rate), Y(axis_of(t->at(f, m), ax)));
    for (const auto& c : curves) {
      svg += "<polyline fill='none' stroke='#1f5fbf' stroke-width='1.2' points='";
      for (const auto& [ts, p] : c) svg += fmt::format("{:.2f},{:.2f} ", X(ts), Y(axis_of(p, ax)));
      svg += "'/>\n";
    }
    for (const auto& [ts, p] : knots)
      svg += fmt::format("<rect x='{:.2f}' y='{:.2f}' width='5' height='5' fill='#d62728'/>\n", X(ts) - 2.5, Y(axis_of(p, ax)) - 2.5);
  }
  svg += fmt::format("<text x='{}' y='{}'>time (s); grey: samples, blue: reconstruction, red: knots, shaded: marker missing</text>\n</svg>\n", left, total_h - 8);
  std::ofstream f(a.output, std::ios::binary);
  if (!f) throw tools::command_error("cannot write " + a.output);
  f << svg;
  f.close();
  if (!f) throw tools::command_error("error writing " + a.output);
  std::printf("%s: marker %s, %zu knots -> %s\n", a.input.c_str(), a.marker.c_str(), knots.size(), a.output.c_str());
}

void setup_plot(CLI::App& app) {
  auto args = std::make_shared<plot_args>();
  auto* cmd = app.add_subcommand("plot", "Plot one marker's samples, knots and reconstruction as SVG (the paper's Figure 2)");
  cmd->add_option("input", args->input, "C3D, TRC or CSV recording")->required();
  cmd->add_option("--marker", args->marker, "marker label")->required();
  cmd->add_option("--err", args->err, "error bound with its unit (e.g. 0.5cm, 5mm)")->capture_default_str();
  cmd->add_option("--max-latency", args->latency, "stream latency bound (e.g. 100ms)")->capture_default_str();
  cmd->add_option("--mode", args->mode, "stream, offline (the paper's greedy) or sync (shared key frames)")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output, "SVG file to write")->required();
  cmd->callback([args] { run_plot(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("plot", setup_plot);

}  // namespace
