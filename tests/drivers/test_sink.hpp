#pragma once
// A thread-safe frame_sink for the driver tests: records frames and events, and lets the test
// wait (bounded) for a condition.
#include <chrono>
#include <cstdint>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <vector>

#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/sim/device_model.hpp"
#include "knotstream/test/corpus.hpp"

namespace knotstream::test {

class recording_sink final : public drivers::frame_sink {
 public:
  void on_frame(frame&& f) override {
    std::lock_guard lock(mutex_);
    frames.push_back(std::move(f));
    cv_.notify_all();
  }
  void on_event(const drivers::source_event& e) override {
    std::lock_guard lock(mutex_);
    events.push_back(e);
    cv_.notify_all();
  }
  /// Wait until `done()` holds (called under the lock) or `limit` passes; returns done().
  bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds limit = std::chrono::seconds(10)) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, limit, done);
  }
  std::size_t count(drivers::source_event_kind k) const {
    std::size_t n = 0;
    for (const auto& e : events) n += e.kind == k;
    return n;
  }
  /// Every counter reported in dropped events, in order.
  std::vector<std::uint64_t> dropped_counters() const {
    std::vector<std::uint64_t> out;
    for (const auto& e : events)
      if (e.kind == drivers::source_event_kind::dropped)
        for (std::uint64_t k = 0; k < e.count; ++k) out.push_back(e.first + k);
    return out;
  }
  std::mutex& mutex() { return mutex_; }

  std::vector<frame> frames;
  std::vector<drivers::source_event> events;

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
};

inline trajectory bundled_trajectory() {
  auto t = formats::load_recording(bundled_recording());
  if (!t) ADD_FAILURE() << t.err().describe();
  return t ? std::move(t).value() : trajectory{};
}

/// A wider recording made of real data: the bundled recording's markers repeated, each copy
/// shifted by 1 m along x, `markers` in all (the emulator's --markers).
inline trajectory tiled(const trajectory& in, std::size_t markers) { return sim::widen_recording(in, markers); }

}  // namespace knotstream::test
