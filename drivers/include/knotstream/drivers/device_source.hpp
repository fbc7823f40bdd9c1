#pragma once
/// \file
/// device_source: the frame_source of a real (or emulated) device over any byte_link. Its thread
/// opens the link, identifies the device, checks the link budget, sets the rate, starts the
/// stream, decodes frames and reconnects with exponential backoff when the link goes away; the
/// decoder keeps its counter across reconnects, so a gap becomes an explicit dropped range.
/// When the link delivers device-arrival notices (USB hotplug, byte_link::watch_arrivals) an
/// arrival wakes the reconnect at once and the polling between arrivals slows down to
/// hotplug_backoff_max; otherwise it polls open() with backoff_min…backoff_max.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "knotstream/drivers/byte_link.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/packets/messages.hpp"

namespace knotstream::drivers {

struct device_options {
  std::uint16_t rate_hz = 0;                           ///< rate to set (60…1000); 0: keep the device's
  std::chrono::milliseconds reply_timeout{1000};       ///< per command of the handshake
  std::chrono::milliseconds backoff_min{50};           ///< first wait before a reopen
  std::chrono::milliseconds backoff_max{2000};         ///< longest wait between reopens
  std::chrono::milliseconds read_timeout{50};          ///< bounds how long stop() waits
  std::chrono::milliseconds stall_timeout{2000};       ///< no byte for this long while streaming:
                                                       ///< the session restarts (reopen + handshake)
  std::chrono::milliseconds hotplug_backoff_max{10000};  ///< with arrival notices (USB hotplug): the
                                                       ///< longest wait between reopens; an arrival
                                                       ///< cuts any wait short
};

class device_source final : public frame_source {
 public:
  /// Takes the link (not yet open). Throws std::invalid_argument for a rate outside 60…1000.
  device_source(std::unique_ptr<byte_link> link, device_options options = {});
  ~device_source() override;

  void start(frame_sink& sink) override;
  void stop() override;
  [[nodiscard]] source_stats stats() const override;
  [[nodiscard]] std::string describe() const override;
  /// The identity of the device last connected (its identify reply), if any. Thread-safe.
  [[nodiscard]] std::optional<source_identity> identity() const override;
  /// Always false: a device has no last frame.
  [[nodiscard]] bool played_through() const override { return false; }
  /// None: what goes wrong with a device arrives as events.
  [[nodiscard]] std::vector<std::string> warnings() const override { return {}; }

  /// True when the link delivers device-arrival notices (USB hotplug) and reconnects wait for
  /// them; false when it polls open() with backoff. Valid after start().
  [[nodiscard]] bool hotplug() const { return hotplug_.load(); }
  /// True when the source gave up for good (a configuration the link cannot carry, a rate the
  /// device refuses): the last error event says why. Thread-safe.
  [[nodiscard]] bool failed() const { return failed_.load(); }

 private:
  struct reply {
    packets::msg_id id;
    std::uint8_t seq;
    std::vector<std::uint8_t> payload;
  };
  class handler;
  enum class session_end { stop, reconnect, fatal };
  enum class wake { timeout, arrival, stop };

  void run();
  session_end session();
  result<reply> transact(packets::msg_id command, std::uint16_t arg, const char* what);
  bool pump(std::chrono::milliseconds timeout, std::string& why);
  void emit(source_event_kind kind, std::string message);
  wake wait_backoff(std::chrono::milliseconds d);
  void on_arrival();
  void publish_stats();

  std::unique_ptr<byte_link> link_;
  device_options options_;
  std::string description_;
  frame_sink* sink_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::atomic<bool> hotplug_{false};
  std::mutex wait_mutex_;
  std::condition_variable wait_cv_;
  bool arrived_ = false;  // guarded by wait_mutex_: an arrival notice not yet acted on

  // Owned by the thread.
  packets::frame_decoder decoder_;
  std::vector<reply> replies_;
  std::vector<std::uint8_t> buf_;
  std::uint8_t seq_ = 0;
  std::uint64_t frames_ = 0;

  mutable std::mutex stats_mutex_;
  source_stats stats_;
  std::optional<packets::identity> identity_;
};

}  // namespace knotstream::drivers
