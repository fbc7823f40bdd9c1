#pragma once
/// \file
/// frame_source / frame_sink: how frames reach the daemon. A source owns its thread (a serial
/// reader, a libusb event thread, replay pacing) and calls the sink from it; the daemon's sink
/// posts each call to the io_context and never blocks the source.
///
/// This is the daemon's adapter over whatever the drivers library offers; the replay source
/// below is implemented here over formats::load_recording.

#include <cstdint>
#include <memory>
#include <string>

#include "knotstream/core/frame.hpp"
#include "knotstream/daemon/session_pipeline.hpp"

namespace knotstream::daemon {

/// Receives a source's frames and events. Called from the source's thread; implementations
/// must be thread-safe and must not block (except throttle()).
class frame_sink {
 public:
  virtual ~frame_sink() = default;
  /// The device is open (again); `id` says what it is.
  virtual void on_connected(const source_identity& id) = 0;
  /// One frame.
  virtual void on_frame(frame f) = 0;
  /// Device frames [begin, end) (device counter numbers) are lost.
  virtual void on_dropped(std::uint64_t begin, std::uint64_t end) = 0;
  /// The device went away (unplugged, tty vanished); the source will try to reconnect.
  virtual void on_disconnected(const std::string& why) = 0;
  /// A device error worth a status line (the source carries on or reconnects).
  virtual void on_error(const std::string& what) = 0;
  /// The source ended for good (a replay reached its end without looping).
  virtual void on_finished() = 0;
  /// Only sources that may wait (replay as fast as possible) call this between frames: it
  /// returns when the daemon has caught up, so a fast replay never overruns the host.
  virtual void throttle() {}
};

/// A source of frames. start() and stop() are called from the daemon's main thread.
class frame_source {
 public:
  virtual ~frame_source() = default;
  /// Start the source's thread. Throws std::runtime_error when the source cannot start.
  virtual void start(frame_sink& sink) = 0;
  /// Stop and join the thread; idempotent. No sink call happens after it returns.
  virtual void stop() = 0;
  /// For logs and STATUS= lines ("replay of jump.c3d at 100 Hz").
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// Options of the replay source.
struct replay_options {
  double rate_hz = 0;     ///< 0 = the recording's rate (a different rate relabels the frames)
  bool paced = true;      ///< real time, or as fast as the daemon takes it
  bool loop = false;      ///< start over at the end (frame counters keep increasing)
};

/// A replay of a C3D or TRC file (formats::load_recording). Throws std::runtime_error naming the
/// file when it cannot be read.
std::unique_ptr<frame_source> make_replay_source(const std::string& path, const replay_options& options);

/// The capture unit on a serial tty (drivers::device_source over a serial link): identifies the
/// device, sets `rate_hz` (0 = keep), reconnects with backoff. Throws std::invalid_argument for a
/// rate outside 60-1000 Hz.
std::unique_ptr<frame_source> make_serial_source(const std::string& device, std::uint32_t baud, double rate_hz);
/// The capture unit over USB (VID:PID, optional serial number). Throws std::runtime_error when
/// libusb cannot be initialised.
std::unique_ptr<frame_source> make_usb_source(std::uint16_t vid, std::uint16_t pid, const std::string& serial, double rate_hz);

}  // namespace knotstream::daemon
