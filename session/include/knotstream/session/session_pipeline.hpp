#pragma once
/// \file
/// session_pipeline: frames and source events in, numbered session records out.
///
/// The one place where a session's records are made: it runs the codec's stream encoder over the
/// frames and wraps every output in a protocol record (DESCRIPTOR, SYNC, KNOTS, GAP, DROP, TIME,
/// DEVICE_EVENT, END), numbered once, encoded once in each form its consumers read
/// (pipeline_config::forms). Every client and the spool are served these same bytes, and
/// `knotstream compress` writes them (version 1) or the records themselves (version 2) to a file. Pure: time arrives as arguments
/// (frame host times, UTC), no I/O, no logging.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "knotstream/codec/descriptor.hpp"
#include "knotstream/core/frame.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/core/units.hpp"
#include "knotstream/session/compression_ratio.hpp"
#include "knotstream/session/session_record.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::session {

/// What the source says about itself when it connects.
struct source_identity {
  std::vector<std::string> labels;  ///< one per channel
  double rate_hz = 0;               ///< frame rate, > 0
  std::string device_model;
  std::string device_serial;
  /// One per channel, or empty: every channel a marker (trajectory::kinds).
  std::vector<channel_kind> kinds;
  /// One per channel, or empty: every channel in mm (trajectory::units). Model outputs only.
  std::vector<std::string> units;
  /// The source's parameter section (a PARAMETERS record after the DESCRIPTOR), if any.
  source_parameters parameters;
  /// The source's analog channels (an ANALOG_SETUP after the DESCRIPTOR); none: no channels.
  /// Their samples come through session_pipeline::push_analog.
  protocol::analog_setup analog;

  /// The source identity of a trajectory's rows: its labels, rate, kinds, units, parameters and
  /// analog channels (the device strings left to the caller).
  [[nodiscard]] static source_identity of(const trajectory& t);
};

/// The bounds of the model-output channels (channel_kind other than marker), each in a unit of
/// its kind (knotstream::parse_bound), converted to each channel's own unit. The defaults are
/// about 0.1 % of the peaks of adult gait (joint angles tens of degrees, forces some N/kg,
/// moments about 1000 Nmm/kg, powers some W/kg): chosen from the quantities, not tuned on a file.
struct model_output_bounds {
  quantity angle{0.1, "deg"};
  quantity force{0.01, "N"};
  quantity moment{1, "Nmm"};
  quantity power{0.01, "W"};
  quantity scalar{0.01, ""};   ///< a bare number: in each scalar channel's own unit (their magnitudes are unknown)

  /// The bound of `kind`; nullptr for markers (their bound is pipeline_config::error_bound_mm).
  [[nodiscard]] const quantity* of(channel_kind kind) const noexcept;
  [[nodiscard]] quantity* of(channel_kind kind) noexcept;
};

/// The forms each record is made in: only those some consumer of the session reads. Plain value
/// type.
struct record_forms {
  /// logged_record::bytes, version 1 (the spool, version 1 clients, a version 1 file; what
  /// session_counters::record_bytes counts).
  bool version1 = true;
  /// logged_record::compact and compact_bare, version 2 wire records (version 2 clients).
  bool version2 = true;
  /// logged_record::message, the record itself (a recording writer, which frames it its own way).
  bool message = false;
};

/// Parameters of a session. Plain value type.
struct pipeline_config {
  double error_bound_mm = 5.0;
  /// Model outputs' bounds. A channel of such a kind goes through the codec scaled by 2^e, the
  /// smallest power of two for which error_bound_mm × 2^-e is within its bound (exact
  /// arithmetic); the DESCRIPTOR's channel table says so (docs/protocol.md §4.12.1).
  model_output_bounds model_bounds{};
  std::chrono::microseconds max_latency{100'000};
  /// A KNOTS batch this often; 0 = max_latency (fewest records). Clamped to [1 frame, max_latency].
  std::chrono::microseconds batch_interval{0};
  /// With batch_interval 0: shorten batches to at most this many samples (frames × markers), at
  /// least one frame; 0 = no limit. Bounds the encoding work done on the frame closing a batch.
  std::uint32_t batch_max_samples = 0;
  std::chrono::milliseconds sync_interval{1000};  ///< a SYNC every this much capture time
  /// A SYNC is a seek point (logged_record::seek_point: it keeps its state for every version 2
  /// client, so a recording made from the stream can be entered there) this often.
  std::chrono::milliseconds seek_interval{10000};
  std::chrono::milliseconds time_interval{1000};  ///< a TIME record every this much capture time
  protocol::session_id session{};
  std::uint64_t first_seq = 0;
  /// Codec layout version to write (codec::encoder_config::codec_version).
  std::uint8_t codec_version = codec::k_codec_version;
  record_forms forms{};  ///< the forms of each record made (the default: both wire versions)
};

/// Session totals (STATS, END, metrics).
struct session_counters {
  std::uint64_t frames_in = 0;        ///< frames pushed
  std::uint64_t frames_dropped = 0;   ///< device frames announced lost (DROP)
  std::uint64_t knot_records = 0;     ///< KNOTS records
  std::uint64_t knots = 0;            ///< knots in them (all channels)
  std::uint64_t payload_bytes = 0;    ///< sum of KNOTS payloads
  std::uint64_t record_bytes = 0;     ///< every session record in version 1, framing included
                                      ///< (counted where record_forms::version1 is made)
  std::uint64_t records = 0;          ///< session records made
  std::uint64_t gaps = 0;             ///< GAP records
  std::uint64_t syncs = 0;            ///< SYNC records
  /// raw_xyz_bytes(frame span, channels): the ratios' base (compression_ratio.hpp), over the
  /// frames the KNOTS records have made final so far
  std::uint64_t raw_bytes = 0;
  std::uint64_t invalid_frames = 0;   ///< frames with the wrong marker count (ignored)
  double max_error_mm = 0;            ///< largest reconstruction error of any committed sample, mm
                                      ///< (the encoder's measurement with the decoder's arithmetic;
                                      ///< never above pipeline_config::error_bound_mm). A model
                                      ///< output counts in its codec units (its error × 2^e, the
                                      ///< channel table), which the same bound holds

  /// The payload ratio, raw_bytes / payload_bytes (0 before any payload).
  [[nodiscard]] double payload_ratio() const { return compression_ratio{raw_bytes, 0, payload_bytes}.payload(); }
};

/// The DESCRIPTOR's channel table of a session of `id` under `config` (what session_pipeline
/// uses): empty when every channel is a marker; else one entry per channel, a model output's with
/// its bound converted to its unit and the power of two its values are scaled by for the codec.
/// Errors: a bound that does not convert to a channel's unit, kinds or units not one per channel.
[[nodiscard]] result<std::vector<protocol::channel_info>> channel_table(const pipeline_config& config,
                                                                        const source_identity& id);

/// A trajectory's analog numbers cut into ANALOG records of `frames_per_record` point frames (at
/// most 2 Mi numbers a record; seq left 0), frame numbers from `first_frame`: what a file of the
/// trial stores.
[[nodiscard]] std::vector<protocol::analog> analog_records(const trajectory& t, std::uint64_t first_frame,
                                                           std::size_t frames_per_record);

/// The session state machine. Not thread-safe (one owner: the io_context). Never throws except
/// std::bad_alloc.
class session_pipeline {
 public:
  /// Start a session for a source: makes the encoder; push() emits the DESCRIPTOR and the first
  /// SYNC with the first frame. Errors: a configuration the codec refuses.
  static result<session_pipeline> create(const pipeline_config& config, const source_identity& id);

  session_pipeline(session_pipeline&&) noexcept;
  session_pipeline& operator=(session_pipeline&&) noexcept;
  ~session_pipeline();

  /// One frame (counter = device frame counter, unwrapped; host_time_ns its arrival). `utc_ns`:
  /// UTC now, for TIME records. A counter jump becomes a DROP (counter_jump) and missing frames
  /// for the codec; a counter going backwards (a device restarted) is rebased to continue.
  void push(const frame& f, std::int64_t utc_ns, std::vector<logged_record>& out);
  /// The device reported frames [begin, end) lost (device counter numbers).
  void dropped(std::uint64_t begin, std::uint64_t end, protocol::drop_reason reason,
               std::vector<logged_record>& out);
  /// The device connected, disconnected or failed: a DEVICE_EVENT.
  void device_event(protocol::device_event_kind kind, const std::string& text,
                    std::vector<logged_record>& out);
  /// The stored analog numbers of session frames [frame_begin, frame_end), sample-major:
  /// (frame_end − frame_begin) × samples_per_frame × the channels of identity().analog. An
  /// ANALOG record. After the first push(); frames in increasing order, not overlapping.
  void push_analog(std::uint64_t frame_begin, std::uint64_t frame_end, std::vector<float> stored,
                   std::vector<logged_record>& out);
  /// The channel table of the DESCRIPTOR (empty: every channel a marker in mm).
  [[nodiscard]] const std::vector<protocol::channel_info>& channels() const noexcept;
  /// Flush the encoder and emit END. Nothing may be pushed afterwards.
  void finish(protocol::end_reason reason, std::vector<logged_record>& out);

  [[nodiscard]] const session_counters& counters() const noexcept;
  [[nodiscard]] std::uint64_t next_seq() const noexcept;
  [[nodiscard]] bool finished() const noexcept;
  [[nodiscard]] bool started() const noexcept;
  /// Session frame number of the next frame (last pushed + 1), or the first frame before any.
  [[nodiscard]] std::uint64_t next_frame() const noexcept;
  [[nodiscard]] const source_identity& identity() const noexcept;
  [[nodiscard]] const pipeline_config& config() const noexcept;

 private:
  struct impl;
  explicit session_pipeline(std::unique_ptr<impl> p);
  std::unique_ptr<impl> impl_;
};

}  // namespace knotstream::session
