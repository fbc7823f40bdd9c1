#pragma once
/// \file
/// knotstreamd's configuration: the TOML file (see systemd/knotstreamd.toml for every key with
/// its default) and the command-line flags that override it. Both are made from one list of keys,
/// config_keys(): the TOML reader, the flags and their --help.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::daemon {

/// Where frames come from.
enum class source_kind : std::uint8_t { replay = 0, serial = 1, usb = 2 };

struct source_config {
  source_kind kind = source_kind::replay;
  std::filesystem::path replay_path;   ///< replay: C3D, TRC or knotstream recording
  double replay_rate_hz = 0;           ///< replay: 0 = the recording's own rate
  bool replay_paced = true;            ///< replay: at the rate (true) or as fast as possible
  bool replay_loop = false;            ///< replay: start over at the end
  std::filesystem::path serial_device; ///< serial: tty path, e.g. /dev/ttyUSB0
  std::uint32_t serial_baud = 3'000'000;
  std::uint16_t usb_vid = 0x1d50;      ///< usb: vendor id
  std::uint16_t usb_pid = 0x6188;       ///< usb: product id
  std::string usb_serial;              ///< usb: optional serial number to match
  double device_rate_hz = 0;           ///< serial/usb: rate to set at start (0 = leave as is)
};

/// codec.batch_interval = "auto": at most this many samples per batch (about 0.2 ms of encoding).
inline constexpr std::uint32_t k_auto_batch_samples = 2048;

struct codec_config {
  double error_bound_mm = 5.0;                       ///< ErrLim, Euclidean, millimetres
  session::model_output_bounds model_bounds{};       ///< model outputs' bounds, each in its own unit
  std::chrono::milliseconds max_latency{100};        ///< every sample covered by knots within this
  std::chrono::milliseconds sync_interval{1000};     ///< SYNC points this often
  /// A KNOTS batch this often (max_latency when longer); 0 = auto: max_latency, shortened so that
  /// a batch holds at most k_auto_batch_samples samples (frames × markers). A batch's encoding work
  /// is done on the frame that closes it: shorter batches spread it over the frames (and shorten
  /// the hold) at the cost of more, smaller KNOTS records.
  std::chrono::milliseconds batch_interval{0};
};

struct listen_config {
  std::string address = "127.0.0.1";  ///< loopback by default; other interfaces are explicit
  std::uint16_t port = 7455;          ///< 0 = any free port (tests)
  std::uint16_t metrics_port = 0;     ///< Prometheus text endpoint; 0 = off
  std::string metrics_address = "127.0.0.1";
  bool metrics_enabled = false;       ///< serve metrics even with metrics_port 0 (any free port: tests)
  /// Connections in their handshake (no HELLO accepted yet) at most, and from one address: a new
  /// one beyond either closes the oldest (peer_address.hpp), so they never crowd out clients.
  std::uint32_t max_handshaking = 16;
  std::uint32_t max_handshaking_per_address = 8;
};

struct delivery_config {
  std::chrono::seconds retention{60};                ///< resume buffer kept in memory
  std::uint64_t retention_max_bytes = 64ull << 20;   ///< and at most this many bytes of it
  std::uint32_t max_clients = 64;                    ///< clients past their handshake (HELLO accepted)
  std::uint64_t client_queue_bytes = 1ull << 20;     ///< per-client bound before live SKIPs
  std::chrono::seconds stall_timeout{10};            ///< a client that reads nothing is dropped
  std::chrono::seconds handshake_timeout{5};         ///< HELLO must arrive within this
};

struct spool_config {
  std::filesystem::path directory;                   ///< empty = no spool
  std::uint64_t rotate_bytes = 256ull << 20;
  std::chrono::seconds rotate_interval{3600};
  std::chrono::milliseconds flush_interval{1000};
};

struct auth_config {
  std::filesystem::path token_file;  ///< empty = no token: only loopback clients are accepted
};

struct log_config {
  std::string level = "info";  ///< trace, debug, info, warn, error, critical, off
  std::filesystem::path file;  ///< empty = standard error (the journal under systemd); reopened on SIGHUP
};

/// The whole configuration. Plain value type.
struct config {
  source_config source;
  codec_config codec;
  listen_config listen;
  delivery_config delivery;
  spool_config spool;
  auth_config auth;
  log_config log;
};

/// How a command-line flag's value is read before it becomes the key's TOML value.
enum class flag_value : std::uint8_t {
  text = 0,     ///< a string: quoted into TOML (paths, durations, sizes, names)
  boolean = 1,  ///< true or false
  integer = 2,
  real = 3,
};

/// One configuration key. The list of them (config_keys()) is the one place a key is named: the
/// TOML reader accepts exactly these, and knotstreamd makes one flag of each, with its --help.
struct config_key {
  std::string_view key;             ///< "section.name", as in the TOML file
  std::string_view flag;            ///< the command-line flag that sets it ("--error-bound")
  flag_value value = flag_value::text;
  std::string_view help;            ///< --help text (the key is shown in front of it)
  std::string_view implies_source;  ///< non-empty: the flag also selects source.kind (unless --source is given)
};

/// Every configuration key, in the order of systemd/knotstreamd.toml and --help.
[[nodiscard]] std::span<const config_key> config_keys();

/// A key set on the command line, its value as text: a string as given, a boolean "true" or
/// "false", a number in decimal.
struct key_override {
  std::string key;
  std::string value;
};

/// The configuration `base` with the command-line values applied, through the same validated
/// parser as the file (origin "command line"), so a bad flag is reported with its key exactly
/// like a bad line in the file. A key whose config_key::implies_source is set also sets
/// source.kind, unless source.kind is among the overrides. Unknown keys are errors.
result<config> apply_overrides(const config& base, std::span<const key_override> overrides);

/// Parse TOML text into a config, starting from the defaults. Unknown keys and values of the
/// wrong type or out of range are errors naming the key (e.g. "codec.error_bound_mm: must be > 0").
/// `origin` names the file in messages. Pure: no file access.
result<config> parse_config(std::string_view toml_text, std::string_view origin);
/// The same over an existing configuration: the keys in `toml_text` replace those of `base`
/// (how command-line flags override the file).
result<config> parse_config(std::string_view toml_text, std::string_view origin, config base);

/// Check cross-field rules (a replay source needs a path, ...). Errors name the key.
result<void> validate(const config& c);

/// The session pipeline's parameters for a codec configuration (batch_interval auto: at most
/// k_auto_batch_samples per batch). The session id and first seq are the caller's.
session::pipeline_config pipeline_config_for(const codec_config& c);

/// Parse "1d50:6188" into vendor and product ids.
result<std::pair<std::uint16_t, std::uint16_t>> parse_vid_pid(std::string_view text);

}  // namespace knotstream::daemon
