#pragma once
/// \file
/// The record types of the knotstream wire protocol and recording format, version 1, as plain
/// value types. docs/protocol.md is the normative specification; field comments cite it.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "knotstream/core/channel.hpp"

namespace knotstream::protocol {

/// The highest protocol version this library speaks (it speaks 1 too). Version 2 frames the
/// records after the WELCOME compactly (docs/protocol.md §9.7); the handshake is version 1's.
inline constexpr std::uint16_t k_protocol_version = 2;
/// The framing version in the stream preamble (changes only if the record framing changes).
inline constexpr std::uint16_t k_framing_version = 1;
/// Stream preamble size in bytes: magic "KNST", framing version, reserved.
inline constexpr std::size_t k_preamble_size = 8;
/// Record header size (type, flags, length) in bytes.
inline constexpr std::size_t k_header_size = 8;
/// CRC trailer size in bytes.
inline constexpr std::size_t k_crc_size = 4;
/// Largest body length any receiver accepts (16 MiB); receivers may configure less.
inline constexpr std::uint32_t k_max_body_length = 16u * 1024u * 1024u;
/// Maximum channel patterns in SUBSCRIBE/RESUME and entries in STATS.
inline constexpr std::size_t k_max_patterns = 1024;
inline constexpr std::size_t k_max_stats_entries = 1024;
/// Largest PARAMETERS section (16 MiB) and most numbers in one ANALOG record (16 Mi).
inline constexpr std::uint32_t k_max_parameters_size = 16u * 1024u * 1024u;
inline constexpr std::uint32_t k_max_analog_values = 16u * 1024u * 1024u;
/// Maximum length in bytes of ERROR and DEVICE_EVENT texts.
inline constexpr std::size_t k_max_text_length = 1024;
/// Nonce and HMAC-SHA256 proof sizes in bytes.
inline constexpr std::size_t k_nonce_size = 32;
inline constexpr std::size_t k_proof_size = 32;

/// Record flag bit 0: a retransmission served from retention after RESUME (informative).
inline constexpr std::uint16_t k_flag_resent = 0x0001;

/// Wire record types. Serialised: values are never renumbered nor reused.
enum class record_type : std::uint16_t {
  challenge = 0x0001,
  hello = 0x0002,
  welcome = 0x0003,
  subscribe = 0x0004,
  resume = 0x0005,
  ping = 0x0006,
  pong = 0x0007,
  heartbeat = 0x0008,
  error = 0x0009,
  end = 0x000A,
  stats_request = 0x000B,
  stats = 0x000C,
  sync_request = 0x000D,
  descriptor = 0x0010,
  knots = 0x0011,
  sync = 0x0012,
  gap = 0x0013,
  drop = 0x0014,
  skip = 0x0015,
  time = 0x0016,
  device_event = 0x0017,
  parameters = 0x0018,
  analog_setup = 0x0019,
  analog = 0x001A,
  index = 0x0020,
};

/// Human-readable name of a record type ("KNOTS"), or "UNKNOWN".
const char* to_string(record_type type) noexcept;

/// A 128-bit session identifier (raw bytes).
using session_id = std::array<std::uint8_t, 16>;
/// A 32-byte handshake nonce.
using nonce = std::array<std::uint8_t, k_nonce_size>;
/// An opaque byte string (codec blobs, proofs).
using bytes = std::vector<std::uint8_t>;

/// Client roles (HELLO). Serialised.
enum class role : std::uint8_t { viewer = 1, recorder = 2, control = 3 };
/// Delivery classes (SUBSCRIBE/RESUME). Serialised.
enum class delivery : std::uint8_t { record = 1, live = 2 };
/// Capability bits (HELLO/WELCOME).
inline constexpr std::uint32_t k_cap_resume = 0x1;
inline constexpr std::uint32_t k_cap_live = 0x2;
inline constexpr std::uint32_t k_cap_sync_request = 0x4;
inline constexpr std::uint32_t k_cap_stats = 0x8;
inline constexpr std::uint32_t k_cap_all = 0xF;

/// ERROR codes. Serialised; receivers accept unknown values.
enum class error_code : std::uint16_t {
  malformed = 1,
  unsupported_version = 2,
  auth_failed = 3,
  forbidden = 4,
  too_many_clients = 5,
  too_slow = 6,
  bad_subscription = 7,
  unexpected_record = 8,
  shutting_down = 9,
  internal = 10,
  timeout = 11,
};

enum class end_reason : std::uint8_t { shutdown = 1, source_ended = 2, error = 3 };
enum class drop_reason : std::uint8_t { device_reported = 1, counter_jump = 2, host_overflow = 3 };
enum class skip_reason : std::uint8_t { live_policy = 1, expired = 2, late_join = 3 };
enum class device_event_kind : std::uint8_t { connected = 1, disconnected = 2, error = 3 };
/// Units of the channels (DESCRIPTOR): every channel a marker position in millimetres, or a
/// channel table (descriptor::channels) giving each channel's kind, unit and bound.
enum class units : std::uint8_t { millimetres = 1, per_channel = 2 };

/// One channel of a DESCRIPTOR's channel table (spec §4.12.1).
struct channel_info {
  channel_kind kind = channel_kind::marker;  ///< any u8 is accepted (unknown kinds are shown as such)
  std::string unit = "mm";                   ///< ≤ 255 bytes
  double error_bound = 0;                    ///< in `unit`, ≥ 0: every decoded sample is within it
  /// Codec values are the channel's values times 2^scale_exponent (exact); a decoder multiplies
  /// what the codec gives by 2^-scale_exponent. DESCRIPTOR.error_bound_mm × 2^-scale_exponent
  /// ≤ error_bound. In [-64, 64].
  std::int8_t scale_exponent = 0;
  friend bool operator==(const channel_info&, const channel_info&) = default;
};

/// CHALLENGE: the server's first record (spec §4.1).
struct challenge {
  std::uint16_t min_version = 1;
  std::uint16_t max_version = 1;
  session_id session{};
  nonce server_nonce{};
  bool auth_required = false;
  std::string server_name;  ///< ≤ 255 bytes
  friend bool operator==(const challenge&, const challenge&) = default;
};

/// HELLO: the client's first record (spec §4.2).
struct hello {
  std::uint16_t min_version = 1;
  std::uint16_t max_version = 1;
  std::uint32_t capabilities = 0;
  protocol::role client_role = role::viewer;
  std::string client_name;  ///< ≤ 255 bytes
  nonce client_nonce{};
  bytes proof;  ///< empty (no token) or k_proof_size bytes
  friend bool operator==(const hello&, const hello&) = default;
};

/// WELCOME: handshake accepted (spec §4.3).
struct welcome {
  std::uint16_t version = 1;
  std::uint32_t capabilities = 0;
  session_id session{};
  std::uint32_t descriptor_epoch = 0;
  std::int64_t server_monotonic_ns = 0;
  std::int64_t server_utc_ns = 0;
  bytes proof;  ///< empty or k_proof_size bytes
  friend bool operator==(const welcome&, const welcome&) = default;
};

/// SUBSCRIBE: delivery class and channel selection (spec §4.4).
struct subscribe {
  protocol::delivery delivery_class = delivery::record;
  std::vector<std::string> patterns;  ///< empty = every channel; each ≤ 255 bytes; ≤ 1024
  friend bool operator==(const subscribe&, const subscribe&) = default;
};

/// RESUME: reconnect and get what was missed after last_seq (spec §4.5).
struct resume {
  session_id session{};
  std::uint64_t last_seq = 0;
  protocol::delivery delivery_class = delivery::record;
  std::vector<std::string> patterns;
  friend bool operator==(const resume&, const resume&) = default;
};

/// PING (spec §4.6).
struct ping {
  std::uint64_t id = 0;
  std::int64_t origin_ns = 0;  ///< sender's monotonic clock
  friend bool operator==(const ping&, const ping&) = default;
};

/// PONG (spec §4.6).
struct pong {
  std::uint64_t id = 0;
  std::int64_t origin_ns = 0;    ///< copied from the PING
  std::int64_t receive_ns = 0;   ///< responder's monotonic clock at PING arrival
  std::int64_t transmit_ns = 0;  ///< responder's monotonic clock at PONG departure
  friend bool operator==(const pong&, const pong&) = default;
};

/// HEARTBEAT (spec §4.7).
struct heartbeat {
  std::uint64_t counter = 0;
  bool reply = false;
  friend bool operator==(const heartbeat&, const heartbeat&) = default;
};

/// ERROR: code and text, then the sender closes (spec §4.8).
struct error_record {
  std::uint16_t code = 0;  ///< an error_code value, or an unknown one
  std::string message;     ///< ≤ 1024 bytes
  friend bool operator==(const error_record&, const error_record&) = default;
};

/// END: session totals, a session record (spec §4.9).
struct end {
  std::uint64_t seq = 0;
  end_reason reason = end_reason::shutdown;
  std::uint64_t frames_in = 0;
  std::uint64_t frames_dropped = 0;
  std::uint64_t knot_records = 0;
  std::uint64_t payload_bytes = 0;
  friend bool operator==(const end&, const end&) = default;
};

/// STATS_REQUEST: ask for one STATS (spec §4.10).
struct stats_request {
  friend bool operator==(const stats_request&, const stats_request&) = default;
};

/// SYNC_REQUEST: ask for a SYNC point (spec §4.10).
struct sync_request {
  friend bool operator==(const sync_request&, const sync_request&) = default;
};

/// One STATS entry.
struct stat_entry {
  std::string name;  ///< ≤ 255 bytes, dotted ("client.lag_ms")
  double value = 0;  ///< never NaN
  friend bool operator==(const stat_entry&, const stat_entry&) = default;
};

/// STATS: named counters (spec §4.11).
struct stats {
  std::vector<stat_entry> entries;  ///< ≤ 1024
  friend bool operator==(const stats&, const stats&) = default;
};

/// DESCRIPTOR: everything a decoder needs for an epoch (spec §4.12). A session record.
struct descriptor {
  std::uint64_t seq = 0;
  session_id session{};
  std::uint32_t epoch = 0;
  double rate_hz = 0;          ///< > 0
  std::uint64_t first_frame = 0;
  double error_bound_mm = 0;   ///< ≥ 0; the codec's bound, in mm for marker channels
  /// millimetres: `channels` is empty; per_channel: `channels` has one entry per label.
  protocol::units position_units = units::millimetres;
  std::string device_model;    ///< ≤ 255 bytes
  std::string device_serial;   ///< ≤ 255 bytes
  std::vector<std::string> labels;  ///< one per channel, ≤ 65535 channels, each ≤ 255 bytes
  bytes codec_descriptor;      ///< opaque codec parameters
  /// With units::per_channel: one per label (written as runs of equal entries, §4.12.1).
  std::vector<channel_info> channels;
  friend bool operator==(const descriptor&, const descriptor&) = default;
};

/// PARAMETERS: the source's own parameter section, kept byte for byte (spec §4.21). A session
/// record; files only (`knotstream compress`), after the DESCRIPTOR.
struct parameters {
  std::uint64_t seq = 0;
  std::uint8_t format = 1;     ///< 1 = a C3D parameter section (knotstream::source_parameters)
  std::uint8_t processor = 0;  ///< for format 1: the C3D processor byte (84, 85, 86)
  bytes section;               ///< the section's bytes (zstd-compressed on the wire and in files)
  friend bool operator==(const parameters&, const parameters&) = default;
};

/// One channel of an ANALOG_SETUP.
struct analog_channel {
  std::string label;        ///< ≤ 255 bytes
  std::string description;  ///< ≤ 255 bytes
  std::string unit;         ///< ≤ 255 bytes
  double scale = 1;         ///< value = (stored - offset) × scale × general_scale; finite
  double offset = 0;        ///< finite
  friend bool operator==(const analog_channel&, const analog_channel&) = default;
};

/// ANALOG_SETUP: the analog channels of the session (spec §4.22). A session record, after the
/// DESCRIPTOR and before any ANALOG; files only.
struct analog_setup {
  std::uint64_t seq = 0;
  double rate_hz = 0;                   ///< > 0
  std::uint32_t samples_per_frame = 1;  ///< analog samples per point frame, ≥ 1
  double general_scale = 1;             ///< finite
  std::vector<analog_channel> channels; ///< 1 to 65 535
  friend bool operator==(const analog_setup&, const analog_setup&) = default;
};

/// ANALOG: the stored analog numbers of point frames [frame_begin, frame_end), lossless (spec
/// §4.23). A session record; files only.
struct analog {
  std::uint64_t seq = 0;
  std::uint64_t frame_begin = 0;
  std::uint64_t frame_end = 0;  ///< > frame_begin
  /// (frame_end − frame_begin) × samples_per_frame × channel count numbers, sample-major
  /// (knotstream::analog_set::stored). Coded losslessly in the body (§4.23).
  std::vector<float> stored;
  /// The ANALOG_SETUP's channel count (≥ 1): the stride of `stored`, whose codings take deltas
  /// per channel (§4.23).
  std::uint16_t channel_count = 0;
  /// Equal fields, `stored` compared bit for bit (a NaN equals the same NaN; -0 is not 0): the
  /// numbers are kept exactly as stored.
  friend bool operator==(const analog& a, const analog& b) noexcept;
};

/// KNOTS: one codec batch completing frames [frame_begin, frame_end) (spec §4.13).
struct knots {
  std::uint64_t seq = 0;
  std::uint32_t epoch = 0;
  std::uint64_t frame_begin = 0;
  std::uint64_t frame_end = 0;
  bytes payload;  ///< opaque codec knot batch
  friend bool operator==(const knots&, const knots&) = default;
};

/// SYNC: decoder state to start decoding at `frame` (spec §4.14).
struct sync {
  std::uint64_t seq = 0;
  std::uint32_t epoch = 0;
  std::uint64_t frame = 0;
  bytes state;  ///< opaque codec sync state
  friend bool operator==(const sync&, const sync&) = default;
};

/// GAP: a channel not seen in frames [frame_begin, frame_end) (spec §4.15).
struct gap {
  std::uint64_t seq = 0;
  std::uint32_t epoch = 0;
  std::uint16_t channel = 0;
  std::uint64_t frame_begin = 0;
  std::uint64_t frame_end = 0;
  friend bool operator==(const gap&, const gap&) = default;
};

/// DROP: device frames [frame_begin, frame_end) lost before encoding (spec §4.16).
struct drop {
  std::uint64_t seq = 0;
  std::uint64_t frame_begin = 0;
  std::uint64_t frame_end = 0;
  drop_reason reason = drop_reason::device_reported;
  friend bool operator==(const drop&, const drop&) = default;
};

/// SKIP: session records [seq_begin, seq_end) this client does not get (spec §4.17).
struct skip {
  std::uint64_t seq_begin = 0;
  std::uint64_t seq_end = 0;
  skip_reason reason = skip_reason::live_policy;
  friend bool operator==(const skip&, const skip&) = default;
};

/// TIME: device frame ↔ device time ↔ host monotonic ↔ UTC (spec §4.18).
struct time_sync {
  std::uint64_t seq = 0;
  std::uint64_t device_frame = 0;
  std::uint64_t device_time_us = 0;
  std::int64_t host_monotonic_ns = 0;
  std::int64_t utc_ns = 0;
  std::uint64_t uncertainty_ns = 0;
  friend bool operator==(const time_sync&, const time_sync&) = default;
};

/// DEVICE_EVENT: the device connected, disconnected or failed (spec §4.19).
struct device_event {
  std::uint64_t seq = 0;
  device_event_kind kind = device_event_kind::connected;
  std::uint64_t frame = 0;
  std::string text;  ///< ≤ 1024 bytes
  friend bool operator==(const device_event&, const device_event&) = default;
};

/// One INDEX entry: a SYNC point of a recording file.
struct index_entry {
  std::uint64_t seq = 0;
  std::uint64_t frame = 0;
  std::uint64_t offset = 0;  ///< file offset of the SYNC record's first byte
  friend bool operator==(const index_entry&, const index_entry&) = default;
};

/// INDEX: SYNC points of a recording, appended at close (spec §4.20).
struct index {
  std::vector<index_entry> entries;
  friend bool operator==(const index&, const index&) = default;
};

/// A record of a type this library does not know: kept so callers can count or forward it.
struct unknown_record {
  std::uint16_t type = 0;
  bytes body;
  friend bool operator==(const unknown_record&, const unknown_record&) = default;
};

/// Any record body.
using message = std::variant<challenge, hello, welcome, subscribe, resume, ping, pong, heartbeat,
                             error_record, end, stats_request, stats, sync_request, descriptor,
                             knots, sync, gap, drop, skip, time_sync, device_event, parameters,
                             analog_setup, analog, index, unknown_record>;

/// A decoded record: its flags and body.
struct record {
  std::uint16_t flags = 0;
  message body;
  friend bool operator==(const record&, const record&) = default;
};

/// The wire type of a message (unknown_record: its own type, cast).
record_type type_of(const message& m) noexcept;
/// True for the session records (spec §4 table), which carry a sequence number.
bool is_session_record(record_type type) noexcept;
/// The sequence number of a session record; nullopt when m is not one.
std::optional<std::uint64_t> session_seq(const message& m) noexcept;

}  // namespace knotstream::protocol
