#pragma once
/// \file
/// frame_source: what the daemon consumes — frames and source events from a device transport or
/// a replay, delivered to a frame_sink on the source's own thread.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "knotstream/core/channel.hpp"
#include "knotstream/core/frame.hpp"
#include "knotstream/packets/frame_decoder.hpp"

namespace knotstream::drivers {

/// Kinds of source event. Serialised in status lines: values never renumbered.
enum class source_event_kind : std::uint8_t {
  connected = 0,     ///< the device answered and streams (message: what it is)
  disconnected = 1,  ///< the link went away (message: why); the source reconnects by itself
  dropped = 2,       ///< frames first … first + count − 1 never arrived
  error = 3,         ///< something the user must act on (message says what); may repeat
};

/// One source event.
struct source_event {
  source_event_kind kind = source_event_kind::error;
  std::string message;
  std::uint64_t first = 0;  ///< dropped: first missing counter (unwrapped)
  std::uint64_t count = 0;  ///< dropped: number of missing frames
};

/// "connected", "disconnected", "dropped", "error".
[[nodiscard]] const char* event_name(source_event_kind k);

/// Implemented by the consumer. Called only from the source's thread, never concurrently; must not
/// block for long (post to your own thread) and must not throw.
class frame_sink {
 public:
  virtual ~frame_sink() = default;
  /// A frame: counter unwrapped and monotonic, device_time_us, host_time_ns (steady clock at
  /// receipt), positions in mm (NaN where occluded) and per-marker status.
  virtual void on_frame(frame&& f) = 0;
  virtual void on_event(const source_event& e) = 0;
};

/// Counters of a source, for status lines and tests.
struct source_stats {
  packets::stream_stats stream;     ///< decoder counters (all zero for a replay)
  std::uint64_t frames = 0;         ///< frames handed to the sink
  std::uint64_t connects = 0;
  std::uint64_t disconnects = 0;
  std::uint64_t errors = 0;
  std::uint64_t arrivals = 0;       ///< device-arrival notices (USB hotplug) that woke a reconnect
};

/// What a source is: its markers, rate and device, for the session's DESCRIPTOR.
struct source_identity {
  std::vector<std::string> labels;  ///< one per marker, in frame order
  double rate_hz = 0;               ///< frames per second the source delivers
  std::string model;                ///< the device's model ("DVMC-8820"), or "replay"
  std::string firmware;             ///< the device's firmware version; empty for a replay
  std::string serial;               ///< the device's serial number; empty for a replay
  std::vector<channel_kind> kinds;  ///< per channel (a replay's model outputs), or empty: markers
  std::vector<std::string> units;   ///< per channel, or empty: every channel in mm
};

/// A producer of frames with its own thread.
class frame_source {
 public:
  virtual ~frame_source() = default;
  /// Start the source's thread; frames and events go to `sink` (which must outlive stop()).
  /// Throws std::logic_error when already started.
  virtual void start(frame_sink& sink) = 0;
  /// Stop and join the thread; idempotent; no sink call happens after it returns.
  virtual void stop() = 0;
  /// Thread-safe snapshot of the counters.
  [[nodiscard]] virtual source_stats stats() const = 0;
  /// What the source reads ("serial /dev/ttyUSB0 @ 921600", "replay walk.c3d @ 240 Hz", ...).
  [[nodiscard]] virtual std::string describe() const = 0;
  /// What the source is: nullopt until it knows (a device before its identify reply).
  /// Thread-safe.
  [[nodiscard]] virtual std::optional<source_identity> identity() const = 0;
  /// True once the source has delivered every frame it holds at least once (a replay past its
  /// recording's last frame); a device never has. Thread-safe.
  [[nodiscard]] virtual bool played_through() const = 0;
  /// What the user must be warned of before relying on the source (a replayed recording cut
  /// short: where, and how many frames it kept), one sentence each; empty when nothing.
  /// Thread-safe.
  [[nodiscard]] virtual std::vector<std::string> warnings() const = 0;
};

}  // namespace knotstream::drivers
