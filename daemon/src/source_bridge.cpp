#include "source_bridge.hpp"

#include <boost/asio/post.hpp>

#include <chrono>
#include <thread>

#include "knotstream/daemon/sources.hpp"

namespace knotstream::daemon {
namespace {

constexpr std::int64_t k_max_frames_in_flight = 8192;  // device frames waiting for the loop
constexpr std::int64_t k_throttle_frames = 64;         // replay: wait beyond this
constexpr std::size_t k_max_early_frames = 4096;       // frames before the device said what it is

}  // namespace

source_bridge::source_bridge(boost::asio::io_context& io, std::weak_ptr<source_listener> listener)
    : io_(io), listener_(std::move(listener)) {}

void source_bridge::attach(const drivers::frame_source& source, const source_config& c) {
  source_ = &source;
  replay_ = c.kind == source_kind::replay;
  loop_ = c.replay_loop;
  unpaced_ = replay_ && !c.replay_paced;
  replay_name_ = c.replay_path.filename().string();
}

template <class F>
void source_bridge::post(F f) {
  boost::asio::post(io_, [w = listener_, f = std::move(f)]() mutable {
    if (auto s = w.lock()) f(*s);
  });
}

// Reads the source's identity (on the source's thread, right after the source set it) and tells
// the loop; false when the source cannot say what it is.
bool source_bridge::announce(const std::string& what) {
  auto id = source_ != nullptr ? identity_of(*source_) : std::nullopt;
  if (!id) return false;
  if (replay_) id->device_serial = replay_name_;
  post([id = std::move(*id), what](source_listener& s) { s.source_connected(id, what); });
  announced_ = true;
  for (auto& f : early_) hand_over(std::move(f));
  early_.clear();
  return true;
}

void source_bridge::hand_over(frame&& f) {
  in_flight_.fetch_add(1);
  // The listener outlives the bridge's use (both are the server's; the post runs only while the
  // listener lives, and the bridge dies with it).
  post([this, f = std::move(f)](source_listener& s) mutable {
    in_flight_.fetch_sub(1);
    s.source_frame(f);
  });
}

void source_bridge::on_frame(frame&& f) {
  if (closed_.load()) return;
  if (!announced_ && !announce(source_ != nullptr ? source_->describe() : std::string("source"))) {
    if (early_.size() < k_max_early_frames) early_.push_back(std::move(f));
    else post([c = f.counter](source_listener& s) { s.source_dropped(c, c + 1, protocol::drop_reason::host_overflow); });
    return;
  }
  if (unpaced_) {
    // "As fast as the sink takes frames": this sink takes them as fast as the loop encodes.
    while (in_flight_.load() > k_throttle_frames && !closed_.load()) std::this_thread::sleep_for(std::chrono::microseconds(200));
  } else if (in_flight_.load() > k_max_frames_in_flight) {
    // The loop is behind a device: drop rather than queue without bound, and say so (DROP).
    if (!overflow_) overflow_ = std::pair{f.counter, f.counter + 1};
    else overflow_->second = f.counter + 1;
    return;
  }
  if (overflow_) {
    auto r = *overflow_;
    overflow_.reset();
    post([r](source_listener& s) { s.source_dropped(r.first, r.second, protocol::drop_reason::host_overflow); });
  }
  hand_over(std::move(f));
}

void source_bridge::on_event(const drivers::source_event& e) {
  switch (e.kind) {
    case drivers::source_event_kind::connected:
      if (!announced_ && !announce(e.message)) {
        post([m = e.message](source_listener& s) { s.source_error("the source connected without saying what it is: " + m); });
      }
      return;
    case drivers::source_event_kind::disconnected:
      announced_ = false;
      if (replay_ && !loop_ && source_ != nullptr && source_->played_through()) {
        post([m = e.message](source_listener& s) { s.source_finished(m); });
      } else {
        post([m = e.message](source_listener& s) { s.source_disconnected(m); });
      }
      return;
    case drivers::source_event_kind::dropped:
      post([b = e.first, n = e.count](source_listener& s) { s.source_dropped(b, b + n, protocol::drop_reason::device_reported); });
      return;
    case drivers::source_event_kind::error:
      post([m = e.message](source_listener& s) { s.source_error(m); });
      return;
  }
}

}  // namespace knotstream::daemon
