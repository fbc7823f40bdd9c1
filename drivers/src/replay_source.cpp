#include "knotstream/drivers/replay_source.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "knotstream/drivers/replay_file.hpp"

namespace knotstream::drivers {

namespace {

/// Natural cubic spline second derivatives of uniformly spaced samples y (spacing 1).
std::vector<double> spline_moments(const std::vector<double>& y) {
  const std::size_t n = y.size();
  std::vector<double> m(n, 0.0);
  if (n < 3) return m;
  // Thomas algorithm on M[i-1] + 4 M[i] + M[i+1] = 6 (y[i+1] - 2 y[i] + y[i-1]), M[0] = M[n-1] = 0.
  std::vector<double> c(n, 0.0), d(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double rhs = 6.0 * (y[i + 1] - 2.0 * y[i] + y[i - 1]);
    const double denom = 4.0 - (i > 1 ? c[i - 1] : 0.0);
    c[i] = 1.0 / denom;
    d[i] = (rhs - (i > 1 ? d[i - 1] : 0.0)) / denom;
  }
  for (std::size_t i = n - 2; i >= 1; --i) {
    m[i] = d[i] - c[i] * m[i + 1];
    if (i == 1) break;
  }
  return m;
}

double spline_eval(const std::vector<double>& y, const std::vector<double>& m, double s) {
  std::size_t i = static_cast<std::size_t>(std::floor(s));
  if (i + 1 >= y.size()) i = y.size() - 2;
  const double b = s - static_cast<double>(i), a = 1.0 - b;
  return a * y[i] + b * y[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) / 6.0;
}

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

trajectory resample_cubic(const trajectory& in, double rate_hz) {
  if (in.rate_hz == rate_hz || in.frames == 0) return in;
  trajectory out;
  out.rate_hz = rate_hz;
  out.first_frame = 0;
  out.labels = in.labels;
  out.original_units = in.original_units;
  const double ratio = in.rate_hz / rate_hz;  // source frames per output frame
  out.resize(static_cast<std::size_t>(std::floor(static_cast<double>(in.frames - 1) / ratio)) + 1);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto& p : out.positions_mm) p = vec3{nan, nan, nan};
  std::vector<double> ys[3], ms[3];
  for (std::size_t mk = 0; mk < in.marker_count(); ++mk) {
    std::size_t f = 0;
    while (f < in.frames) {
      if (!in.is_valid(f, mk)) {
        ++f;
        continue;
      }
      std::size_t end = f;
      while (end < in.frames && in.is_valid(end, mk)) ++end;
      // Run [f, end): output frames whose source time falls inside it.
      const std::size_t len = end - f;
      for (auto& y : ys) y.clear();
      for (std::size_t k = f; k < end; ++k) {
        ys[0].push_back(in.at(k, mk).x);
        ys[1].push_back(in.at(k, mk).y);
        ys[2].push_back(in.at(k, mk).z);
      }
      for (int c = 0; c < 3; ++c) ms[c] = spline_moments(ys[c]);
      const auto j0 = static_cast<std::size_t>(std::ceil(static_cast<double>(f) / ratio - 1e-9));
      for (std::size_t j = j0; j < out.frames; ++j) {
        const double s = static_cast<double>(j) * ratio - static_cast<double>(f);
        if (s > static_cast<double>(len - 1) + 1e-9) break;
        vec3 p;
        if (len == 1) {
          p = in.at(f, mk);
        } else {
          const double sc = std::min(std::max(s, 0.0), static_cast<double>(len - 1));
          p = {spline_eval(ys[0], ms[0], sc), spline_eval(ys[1], ms[1], sc), spline_eval(ys[2], ms[2], sc)};
        }
        out.positions_mm[out.index(j, mk)] = p;
        out.valid[out.index(j, mk)] = 1;
      }
      f = end;
    }
  }
  return out;
}

replay_source::replay_source(trajectory recording, replay_options options, std::string name)
    : options_(options), name_(std::move(name)) {
  if (recording.frames == 0 || recording.marker_count() == 0)
    throw std::invalid_argument("replay of " + name_ + ": the recording has no frames or no markers");
  if (!(recording.rate_hz > 0)) throw std::invalid_argument("replay of " + name_ + ": the recording has no frame rate");
  if (options_.rate_hz < 0 || options_.rate_hz > 1000)
    throw std::invalid_argument("replay rate " + std::to_string(options_.rate_hz) + " Hz is outside 0-1000 Hz");
  rec_ = options_.rate_hz > 0 ? resample_cubic(recording, options_.rate_hz) : std::move(recording);
}

std::unique_ptr<replay_source> replay_source::from_file(const std::filesystem::path& path, replay_options options) {
  std::optional<recording_cut> cut;
  auto rec = load_replay_recording(path, &cut);
  if (!rec) throw std::runtime_error(rec.err().describe());
  auto src = std::make_unique<replay_source>(std::move(rec).value(), options, path.filename().string());
  src->cut_ = cut;
  return src;
}

replay_source::~replay_source() { stop(); }

void replay_source::start(frame_sink& sink) {
  if (thread_.joinable()) throw std::logic_error("replay_source already started");
  stop_.store(false);
  thread_ = std::thread([this, &sink] { run(sink); });
}

void replay_source::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

source_stats replay_source::stats() const {
  source_stats s;
  s.frames = frames_.load();
  s.connects = 1;
  return s;
}

std::string replay_source::describe() const {
  return "replay " + name_ + " @ " + std::to_string(rec_.rate_hz) + " Hz" + (options_.paced ? "" : " (unpaced)") +
         (options_.loop ? " (loop)" : "");
}

std::optional<source_identity> replay_source::identity() const {
  source_identity id;
  id.labels = rec_.labels;
  id.rate_hz = rec_.rate_hz;
  id.model = "replay";
  id.kinds = rec_.kinds;
  id.units = rec_.units;
  return id;
}

bool replay_source::played_through() const { return frames_.load() >= rec_.frames; }

std::vector<std::string> replay_source::warnings() const {
  std::vector<std::string> w;
  if (cut_) w.push_back("replay of " + name_ + ": the knotstream recording was " + cut_->describe() + "; only those are played");
  if (const auto n = rec_.analog.channel_count(); n > 0)
    w.push_back("replay of " + name_ + ": its " + std::to_string(n) +
                " analog channels are not streamed (a session carries the points; `knotstream compress` keeps "
                "analog data in a file)");
  return w;
}

void replay_source::run(frame_sink& sink) {
  source_event connected;
  connected.kind = source_event_kind::connected;
  connected.message = describe() + ", " + std::to_string(rec_.marker_count()) + " markers";
  sink.on_event(connected);
  const auto t0 = std::chrono::steady_clock::now();
  const double period_s = 1.0 / rec_.rate_hz;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = rec_.marker_count();
  for (std::uint64_t counter = 0; !stop_.load(); ++counter) {
    const std::size_t f = static_cast<std::size_t>(counter % rec_.frames);
    if (counter > 0 && f == 0 && !options_.loop) break;
    if (options_.paced) {
      const auto due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(static_cast<double>(counter) * period_s));
      // Sleep in slices so that stop() is never kept waiting long, whatever the rate.
      while (!stop_.load() && std::chrono::steady_clock::now() < due)
        std::this_thread::sleep_until(std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(20)));
      if (stop_.load()) break;
    }
    frame fr;
    fr.counter = counter;
    fr.device_time_us = static_cast<std::uint64_t>(std::llround(static_cast<double>(counter) * period_s * 1e6));
    fr.host_time_ns = steady_now_ns();
    fr.positions_mm.resize(n);
    fr.status.resize(n);
    for (std::size_t m = 0; m < n; ++m) {
      const bool ok = rec_.is_valid(f, m);
      fr.status[m] = ok ? marker_status::visible : marker_status::occluded;
      fr.positions_mm[m] = ok ? rec_.at(f, m) : vec3{nan, nan, nan};
    }
    sink.on_frame(std::move(fr));
    frames_.fetch_add(1);
  }
  source_event end;
  end.kind = source_event_kind::disconnected;
  end.message = stop_.load() ? "replay stopped" : "end of recording";
  sink.on_event(end);
}

}  // namespace knotstream::drivers
