#pragma once
/// \file
/// device_model: the emulated DVMC-8820-style device as a pure state machine — command handling,
/// frame generation from a recording and seeded fault scheduling (docs/device.md §7). It owns no
/// descriptor, thread or clock: the caller passes device time in microseconds and moves bytes.
/// Not thread-safe (one owner).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/packet_decoder.hpp"

namespace knotstream::sim {

/// Which faults to inject, each with its own probability per frame. All drawn from `seed` and
/// the frame counter only, so a run is reproducible whatever the timing.
struct fault_config {
  std::uint64_t seed = 1;
  std::uint64_t fault_after = 10;       ///< frames sent before the first fault may happen
  std::uint64_t fault_before = UINT64_MAX;  ///< no fault once this many frames were generated
  double garbage = 0;                   ///< 1–64 random bytes (never 0xA5) before a frame
  double bitflip = 0;                   ///< one bit of the payload or CRC flipped
  double drop = 0;                      ///< the frame is not sent
  double occlusion = 0;                 ///< an occlusion burst starts
  std::uint32_t occlusion_frames = 20;  ///< frames a burst lasts
  double low_quality = 0;               ///< one visible marker of the frame flagged low quality
  double stall = 0;                     ///< output pauses, then the backlog follows
  std::uint32_t stall_ms = 200;
  double disconnect_every_s = 0;        ///< unplug every this many seconds of streaming (0: never)
  std::uint32_t disconnect_ms = 500;    ///< how long an unplug lasts
};

/// What the device says about itself and how it starts.
struct device_config {
  std::string serial = "SIM0001";
  std::string firmware = "sim-1.0";
  packets::encoding frame_encoding = packets::encoding::int32_centi_mm;
  std::uint32_t link_baud = 12'000'000;  ///< claimed line rate (0: USB, no limit)
  std::uint16_t rate_hz = 0;             ///< initial rate; 0: the recording's, clamped to 60…1000
  std::uint64_t counter_start = 0;       ///< counter of the first frame (the wire carries the low 32 bits)
  bool loop = true;                      ///< replay the recording from the start at its end; without
                                         ///< it the device refuses start after the last frame
  bool autostart = false;                ///< stream without waiting for a start command
};

/// Kinds of fault. Values appear in fault logs: never renumbered.
enum class fault_kind : std::uint8_t {
  garbage = 0, bitflip = 1, drop = 2, occlusion = 3, stall = 4, disconnect = 5, low_quality = 6,
  undelivered = 7,  ///< not injected: a frame sent but lost in the tty (device_model::undelivered)
};

/// "garbage", "bitflip", ...
[[nodiscard]] const char* fault_name(fault_kind k);

/// One injected fault.
struct fault_event {
  fault_kind kind = fault_kind::garbage;
  std::uint64_t counter = 0;            ///< counter of the frame it affected (or that followed it)
  std::uint64_t detail = 0;             ///< garbage: bytes; bitflip: bit index in the packet;
                                        ///< occlusion: frames; stall, disconnect: milliseconds
  std::vector<std::uint16_t> markers;   ///< occlusion: the markers hidden; low_quality: the marker
};

/// What the shell must do after emit_next().
struct emit_action {
  std::uint32_t stall_ms = 0;       ///< hold output back this long (frames keep coming)
  std::uint32_t disconnect_ms = 0;  ///< unplug now for this long
};

/// Totals, for the status line and the tests.
struct device_counters {
  std::uint64_t frames_generated = 0;  ///< counters used (sent or lost)
  std::uint64_t frames_sent = 0;       ///< handed to the transport, less those it did not deliver
  std::uint64_t frames_undelivered = 0;  ///< handed to the transport but never read by the host
  std::uint64_t garbage_bytes = 0;
  std::uint64_t bitflips = 0;
  std::uint64_t drops = 0;
  std::uint64_t occlusion_bursts = 0;
  std::uint64_t low_quality = 0;
  std::uint64_t stalls = 0;
  std::uint64_t disconnects = 0;
  std::uint64_t frames_lost_unplugged = 0;
  std::uint64_t commands = 0;
  std::uint64_t command_errors = 0;
};

/// A recording with `markers` markers made of the given one: its markers repeated, copy c shifted
/// by c metres along x and labelled "<label>_<c>", cut at `markers`. For emulating large marker
/// sets (100+ at 1000 Hz) from a real recording. Pure.
[[nodiscard]] trajectory widen_recording(const trajectory& in, std::size_t markers);

class device_model {
 public:
  /// `recording` must have at least one frame and one marker (asserted); markers beyond 1024 are
  /// not sent.
  device_model(trajectory recording, device_config config, fault_config faults);

  /// Bytes from the host at device time `now_us`; replies are appended to `out`.
  void receive(std::span<const std::uint8_t> bytes, std::uint64_t now_us, std::vector<std::uint8_t>& out);

  /// True while frames are due (started and not at the end of a non-looping recording).
  [[nodiscard]] bool streaming() const { return streaming_; }
  /// True once a non-looping recording sent its last frame: from then on nothing is streamed and
  /// start is refused (error not_ready, "the recording ended ...").
  [[nodiscard]] bool ended() const { return ended_; }
  /// Device time of the next frame, microseconds.
  [[nodiscard]] std::uint64_t next_due_us() const;
  /// Generate the next frame (with its faults): bytes appended to `out` unless it is dropped or
  /// the device is unplugged. Call only while streaming().
  emit_action emit_next(std::vector<std::uint8_t>& out);
  /// The shell could not deliver these frames, which emit_next() handed out: they were still
  /// queued, or unread in the tty, when it was pulled (or the emulator stopped), or did not fit
  /// its queue. Each counts as undelivered instead of sent, joins missing() and the fault log
  /// (kind undelivered). The shell reports each frame it sent at most once.
  void undelivered(std::span<const std::uint64_t> counters);
  /// True while an unplug is in progress at device time `now_us`.
  [[nodiscard]] bool unplugged(std::uint64_t now_us) const { return now_us < unplugged_until_us_; }

  [[nodiscard]] std::uint16_t rate_hz() const { return rate_hz_; }
  [[nodiscard]] const packets::identity& identity() const { return identity_; }
  [[nodiscard]] const std::vector<fault_event>& faults() const { return log_; }
  [[nodiscard]] const device_counters& counters() const { return counters_; }
  /// Counters of every frame the host cannot receive (dropped, bit-flipped, lost while
  /// unplugged, undelivered), in order: what a correct driver reports as dropped ranges.
  [[nodiscard]] const std::vector<std::uint64_t>& missing() const { return missing_; }
  /// The frame (positions as stored in the recording, occlusion faults applied) for a counter
  /// that was generated; for tests that compare what arrived.
  [[nodiscard]] const frame& last_frame() const { return frame_; }
  /// The recording being played.
  [[nodiscard]] const trajectory& recording() const { return rec_; }

 private:
  void handle(const packets::packet& p, std::uint64_t now_us, std::vector<std::uint8_t>& out);
  [[nodiscard]] double roll(std::uint64_t counter, std::uint64_t salt) const;
  [[nodiscard]] std::uint64_t draw(std::uint64_t counter, std::uint64_t salt) const;
  void fill_frame(std::uint64_t counter);

  trajectory rec_;
  device_config cfg_;
  fault_config faults_;
  packets::identity identity_;
  packets::packet_decoder commands_;
  std::uint16_t rate_hz_ = 100;
  bool streaming_ = false;
  bool ended_ = false;
  double next_due_us_ = 0;
  std::uint64_t next_counter_ = 0;
  std::uint64_t index_ = 0;             // recording frame played next
  std::uint64_t streamed_frames_ = 0;   // frames generated while streaming, for disconnect timing
  double streamed_s_ = 0;
  double next_disconnect_s_ = 0;
  std::uint64_t unplugged_until_us_ = 0;
  std::uint64_t occlusion_left_ = 0;
  std::vector<std::uint16_t> occluded_;
  frame frame_;
  std::vector<std::uint8_t> packet_;
  std::vector<fault_event> log_;
  std::vector<std::uint64_t> missing_;
  device_counters counters_;
};

}  // namespace knotstream::sim
