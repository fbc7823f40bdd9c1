#pragma once
// source_bridge: the frame_sink the source calls on its own thread. Every call becomes a post
// to the io_context, to a source_listener (the session); the device is never blocked — the loop
// falling behind a device drops frames and says so (DROP host_overflow), and only an unpaced
// replay is held back (throttled) until the loop has caught up. Frames that come before the
// source can say what it is wait here and follow the announcement.
#include <boost/asio/io_context.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "knotstream/daemon/config.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::daemon {

/// What the source tells the session, on the io_context.
class source_listener {
 public:
  virtual ~source_listener() = default;
  virtual void source_connected(const session::source_identity& id, const std::string& what) = 0;
  virtual void source_frame(const frame& f) = 0;
  /// Frames [first, end) never reached the session.
  virtual void source_dropped(std::uint64_t first, std::uint64_t end, protocol::drop_reason reason) = 0;
  virtual void source_disconnected(const std::string& why) = 0;
  virtual void source_error(const std::string& what) = 0;
  /// A replay that does not loop played to its end.
  virtual void source_finished(const std::string& why) = 0;
};

class source_bridge final : public drivers::frame_sink {
 public:
  source_bridge(boost::asio::io_context& io, std::weak_ptr<source_listener> listener);

  /// Name the source before it starts (its identity is read when it connects) and how it is
  /// configured (a replay ends the session at its end; an unpaced one is throttled).
  void attach(const drivers::frame_source& source, const source_config& c);
  /// Take no more frames (shutdown): a throttled replay lets go. Any thread.
  void close() noexcept { closed_ = true; }

  void on_frame(frame&& f) override;
  void on_event(const drivers::source_event& e) override;

 private:
  template <class F>
  void post(F f);
  bool announce(const std::string& what);
  void hand_over(frame&& f);

  boost::asio::io_context& io_;
  std::weak_ptr<source_listener> listener_;
  // Set by attach() before the source starts; read on the source's thread.
  const drivers::frame_source* source_ = nullptr;
  bool replay_ = false;   // a replay that played to its end reports "disconnected": the end
  bool loop_ = false;     // a looping replay never ends by itself
  bool unpaced_ = false;  // an unpaced replay may be held back (throttled); a device never is
  std::string replay_name_;
  std::atomic<std::int64_t> in_flight_{0};
  std::atomic<bool> closed_{false};
  // Source-thread state. A host overflow range not yet announced. Whether this connection has
  // been announced to the loop: a device streams as soon as it acknowledges "start", so its
  // first frames can come before its connected event (and, the first time, before it can say
  // what it is): those wait in early_, in order, and follow the announcement.
  std::optional<std::pair<std::uint64_t, std::uint64_t>> overflow_;
  bool announced_ = false;
  std::vector<frame> early_;
};

}  // namespace knotstream::daemon
