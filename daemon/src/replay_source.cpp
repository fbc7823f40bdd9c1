// The replay source: a recording played as a device would stream it, on its own thread.
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "knotstream/daemon/frame_source.hpp"
#include "knotstream/formats/load.hpp"

namespace knotstream::daemon {
namespace {

class replay_source final : public frame_source {
 public:
  replay_source(std::string path, trajectory t, const replay_options& o)
      : path_(std::move(path)), traj_(std::move(t)), options_(o) {
    rate_ = options_.rate_hz > 0 ? options_.rate_hz : traj_.rate_hz;
    if (!(rate_ > 0)) throw std::runtime_error(path_ + ": the recording has no frame rate; set source.rate_hz");
    if (traj_.frames == 0 || traj_.marker_count() == 0) throw std::runtime_error(path_ + ": the recording has no frames or markers");
  }
  ~replay_source() override { stop(); }

  void start(frame_sink& sink) override {
    stop_ = false;
    thread_ = std::thread([this, &sink] { run(sink); });
  }
  void stop() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  [[nodiscard]] std::string describe() const override {
    return "replay of " + path_ + " (" + std::to_string(traj_.marker_count()) + " markers, " +
           std::to_string(traj_.frames) + " frames) at " + std::to_string(rate_) + " Hz" +
           (options_.paced ? "" : ", as fast as possible") + (options_.loop ? ", looping" : "");
  }

 private:
  void run(frame_sink& sink) {
    source_identity id;
    id.labels = traj_.labels;
    id.rate_hz = rate_;
    id.device_model = "replay";
    id.device_serial = std::filesystem::path(path_).filename().string();
    sink.on_connected(id);
    const std::uint64_t base = traj_.first_frame > 0 ? static_cast<std::uint64_t>(traj_.first_frame) : 0;
    const auto t0 = std::chrono::steady_clock::now();
    std::uint64_t k = 0;  // frames played, over every loop
    do {
      for (std::size_t i = 0; i < traj_.frames && !stop_; ++i, ++k) {
        if (options_.paced) {
          std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(static_cast<std::int64_t>(double(k) * 1e9 / rate_)));
        } else {
          sink.throttle();
        }
        frame f = traj_.frame_at(i);
        f.counter = base + k;
        f.device_time_us = static_cast<std::uint64_t>(std::llround(double(k) * 1e6 / rate_));
        f.host_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch()).count();
        sink.on_frame(std::move(f));
      }
    } while (options_.loop && !stop_);
    if (!stop_) sink.on_finished();
  }

  std::string path_;
  trajectory traj_;
  replay_options options_;
  double rate_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace

std::unique_ptr<frame_source> make_replay_source(const std::string& path, const replay_options& options) {
  auto t = formats::load_recording(path);
  if (!t) throw std::runtime_error(t.err().describe());
  return std::make_unique<replay_source>(path, std::move(*t), options);
}

}  // namespace knotstream::daemon
