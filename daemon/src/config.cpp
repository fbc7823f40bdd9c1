#include "knotstream/daemon/config.hpp"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include "knotstream/core/units.hpp"

namespace knotstream::daemon {
namespace {

// One handler per key: it reads the TOML node into the config or says what is wrong with it.
using handler = std::function<result<void>(const toml::node&, config&)>;

error key_error(std::string_view key, const std::string& what) {
  return make_error(std::string(key) + ": " + what);
}

// Field accessors are written as lambdas over config& so nested structs need no pointer games.
template <class Get>
handler string_key(Get get) {
  return [get](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a string");
    get(c) = v->get();
    return {};
  };
}

template <class Get>
handler path_key(Get get) {
  return [get](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a string (a path)");
    get(c) = std::filesystem::path(v->get());
    return {};
  };
}

template <class Get>
handler bool_key(Get get) {
  return [get](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_boolean();
    if (v == nullptr) return make_error("must be true or false");
    get(c) = v->get();
    return {};
  };
}

template <class Get>
handler uint_key(Get get, std::uint64_t min, std::uint64_t max) {
  return [get, min, max](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_integer();
    if (v == nullptr) return make_error("must be an integer");
    const std::int64_t x = v->get();
    if (x < 0 || static_cast<std::uint64_t>(x) < min || static_cast<std::uint64_t>(x) > max) {
      return make_error("must be between " + std::to_string(min) + " and " + std::to_string(max));
    }
    using T = std::remove_reference_t<decltype(get(c))>;
    get(c) = static_cast<T>(x);
    return {};
  };
}

template <class Get>
handler real_key(Get get, double min_exclusive, double max) {
  return [get, min_exclusive, max](const toml::node& n, config& c) -> result<void> {
    double x = 0;
    if (const auto* f = n.as_floating_point()) x = f->get();
    else if (const auto* i = n.as_integer()) x = static_cast<double>(i->get());
    else return make_error("must be a number");
    if (!std::isfinite(x) || x <= min_exclusive || x > max) {
      std::ostringstream msg;
      msg << "must be > " << min_exclusive << " and <= " << max;
      return make_error(msg.str());
    }
    get(c) = x;
    return {};
  };
}

template <class Duration, class Get>
handler duration_key(Get get, std::chrono::microseconds min, std::chrono::microseconds max) {
  return [get, min, max](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a duration string such as \"100ms\" or \"2s\"");
    auto d = parse_duration(v->get());
    if (!d) return d.err();
    if (*d < min || *d > max) return make_error("out of range");
    get(c) = std::chrono::duration_cast<Duration>(*d);
    if (get(c).count() == 0 && d->count() != 0) return make_error("too fine for this setting");
    return {};
  };
}

template <class Get>
handler bytes_key(Get get) {
  return [get](const toml::node& n, config& c) -> result<void> {
    if (const auto* i = n.as_integer()) {
      if (i->get() <= 0) return make_error("must be positive");
      get(c) = static_cast<std::uint64_t>(i->get());
      return {};
    }
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a size such as 1048576, \"64MiB\" or \"512KiB\"");
    std::string_view s = v->get();
    std::uint64_t value = 0;
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc{} || end == s.data()) return make_error("not a size: '" + std::string(s) + "'");
    std::string_view unit(end, static_cast<std::size_t>(s.data() + s.size() - end));
    while (!unit.empty() && unit.front() == ' ') unit.remove_prefix(1);
    std::uint64_t scale = 0;
    if (unit.empty() || unit == "B") scale = 1;
    else if (unit == "KiB") scale = 1ull << 10;
    else if (unit == "MiB") scale = 1ull << 20;
    else if (unit == "GiB") scale = 1ull << 30;
    else return make_error("unknown size unit '" + std::string(unit) + "' (use B, KiB, MiB, GiB)");
    if (value == 0 || value > (1ull << 44) / scale) return make_error("out of range");
    get(c) = value * scale;
    return {};
  };
}

// The key table: every key once, with its flag, its help and its reader. config_keys(), the TOML
// reader and knotstreamd's flags are all made from it (adding a key is one row here).
struct key_row {
  config_key info;
  handler read;
};

handler source_kind_key() {
  return [](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be \"replay\", \"serial\" or \"usb\"");
    if (v->get() == "replay") c.source.kind = source_kind::replay;
    else if (v->get() == "serial") c.source.kind = source_kind::serial;
    else if (v->get() == "usb") c.source.kind = source_kind::usb;
    else return make_error("must be \"replay\", \"serial\" or \"usb\", not \"" + v->get() + "\"");
    return {};
  };
}

handler usb_id_key() {
  return [](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a string \"VID:PID\" in hex, e.g. \"1d50:6188\"");
    auto ids = parse_vid_pid(v->get());
    if (!ids) return ids.err();
    c.source.usb_vid = ids->first;
    c.source.usb_pid = ids->second;
    return {};
  };
}

handler error_bound_key() {
  return [](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a length string such as \"0.5cm\" or \"5mm\"");
    auto mm = parse_length_mm(v->get());
    if (!mm) return mm.err();
    if (!(*mm > 0) || *mm > 1000) return make_error("must be > 0 and at most 1 m");
    c.codec.error_bound_mm = *mm;
    return {};
  };
}

// codec.error_bound_angle and its kin: a model output's bound, in a unit of its kind.
handler model_bound_key(channel_kind kind) {
  return [kind](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    if (v == nullptr) return make_error("must be a string with a unit (" + std::string(bound_units(kind)) + ")");
    auto q = parse_bound(v->get(), kind);
    if (!q) return q.err();
    if (!(q->value > 0)) return make_error("must be above 0");
    *c.codec.model_bounds.of(kind) = *q;
    return {};
  };
}

handler batch_interval_key() {
  using namespace std::chrono_literals;
  return [](const toml::node& n, config& c) -> result<void> {
    if (const auto* v = n.as_string(); v != nullptr && v->get() == "auto") {
      c.codec.batch_interval = 0ms;
      return {};
    }
    return duration_key<std::chrono::milliseconds>([](config& k) -> auto& { return k.codec.batch_interval; }, 1ms, 60s)(n, c);
  };
}

handler log_level_key() {
  return [](const toml::node& n, config& c) -> result<void> {
    const auto* v = n.as_string();
    static const char* const levels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
    if (v != nullptr) {
      for (const char* l : levels) {
        if (v->get() == l) {
          c.log.level = l;
          return {};
        }
      }
    }
    return make_error("must be one of trace, debug, info, warn, error, critical, off");
  };
}

const std::vector<key_row>& key_table() {
  using namespace std::chrono_literals;
  using fv = flag_value;
  static const std::vector<key_row> table = {
      {{"source.kind", "--source", fv::text, "replay, serial or usb", ""}, source_kind_key()},
      {{"source.path", "--replay", fv::text, "recording to replay (C3D, TRC or a knotstream recording .ksr); implies --source replay", "replay"},
       path_key([](config& c) -> auto& { return c.source.replay_path; })},
      {{"source.rate_hz", "--rate", fv::real, "replay rate in Hz, resampled by a cubic spline (0 = the recording's own)", ""},
       real_key([](config& c) -> auto& { return c.source.replay_rate_hz; }, -1e-300, 1000)},
      {{"source.paced", "--paced", fv::boolean, "replay in real time (true) or as fast as possible (false)", ""},
       bool_key([](config& c) -> auto& { return c.source.replay_paced; })},
      {{"source.loop", "--loop", fv::boolean, "start the replay over at its end", ""},
       bool_key([](config& c) -> auto& { return c.source.replay_loop; })},
      {{"source.device", "--device", fv::text, "serial tty of the capture unit; implies --source serial", "serial"},
       path_key([](config& c) -> auto& { return c.source.serial_device; })},
      {{"source.baud", "--baud", fv::integer, "serial link speed", ""},
       uint_key([](config& c) -> auto& { return c.source.serial_baud; }, 9600, 12'000'000)},
      {{"source.usb_id", "--usb-id", fv::text, "VID:PID of the USB capture unit (hex); implies --source usb", "usb"}, usb_id_key()},
      {{"source.usb_serial", "--usb-serial", fv::text, "only the USB unit with this serial number", ""},
       string_key([](config& c) -> auto& { return c.source.usb_serial; })},
      {{"source.device_rate_hz", "--device-rate", fv::real, "frame rate to set on the device, 60-1000 Hz (0 = keep)", ""},
       real_key([](config& c) -> auto& { return c.source.device_rate_hz; }, -1e-300, 1000)},
      {{"codec.error_bound", "--error-bound", fv::text, "ErrLim, e.g. 5mm or 0.5cm", ""}, error_bound_key()},
      {{"codec.error_bound_angle", "--error-bound-angle", fv::text, "bound of joint angles (model outputs), e.g. 0.1deg", ""},
       model_bound_key(channel_kind::angle)},
      {{"codec.error_bound_force", "--error-bound-force", fv::text, "bound of joint forces, e.g. 0.01N (N/kg channels: per kg)", ""},
       model_bound_key(channel_kind::force)},
      {{"codec.error_bound_moment", "--error-bound-moment", fv::text, "bound of joint moments, e.g. 1Nmm (Nmm/kg channels: per kg)", ""},
       model_bound_key(channel_kind::moment)},
      {{"codec.error_bound_power", "--error-bound-power", fv::text, "bound of joint powers, e.g. 0.01W (W/kg channels: per kg)", ""},
       model_bound_key(channel_kind::power)},
      {{"codec.error_bound_scalar", "--error-bound-scalar", fv::text, "bound of other model outputs, in their own unit, e.g. 0.01", ""},
       model_bound_key(channel_kind::scalar)},
      {{"codec.max_latency", "--max-latency", fv::text, "e.g. 100ms", ""},
       duration_key<std::chrono::milliseconds>([](config& c) -> auto& { return c.codec.max_latency; }, 1ms, 60s)},
      {{"codec.batch_interval", "--batch-interval", fv::text, "a KNOTS batch this often, e.g. 10ms, or auto (default)", ""},
       batch_interval_key()},
      {{"codec.sync_interval", "--sync-interval", fv::text, "SYNC points this often, e.g. 1s", ""},
       duration_key<std::chrono::milliseconds>([](config& c) -> auto& { return c.codec.sync_interval; }, 10ms, 3600s)},
      {{"listen.address", "--listen", fv::text, "IP address to listen on (default 127.0.0.1: loopback only)", ""},
       string_key([](config& c) -> auto& { return c.listen.address; })},
      {{"listen.port", "--port", fv::integer, "TCP port (0 = any free port)", ""},
       uint_key([](config& c) -> auto& { return c.listen.port; }, 0, 65535)},
      {{"listen.metrics_port", "--metrics-port", fv::integer, "Prometheus HTTP port (0 = off)", ""},
       uint_key([](config& c) -> auto& { return c.listen.metrics_port; }, 0, 65535)},
      {{"listen.metrics_address", "--metrics-address", fv::text, "IP address of the Prometheus endpoint (default 127.0.0.1)", ""},
       string_key([](config& c) -> auto& { return c.listen.metrics_address; })},
      {{"listen.max_handshaking", "--max-handshaking", fv::integer,
        "connections in their handshake at most; a new one beyond closes the oldest", ""},
       uint_key([](config& c) -> auto& { return c.listen.max_handshaking; }, 1, 4096)},
      {{"listen.max_handshaking_per_address", "--max-handshaking-per-address", fv::integer,
        "and from one IP address (IPv4-mapped IPv6 counts as IPv4)", ""},
       uint_key([](config& c) -> auto& { return c.listen.max_handshaking_per_address; }, 1, 4096)},
      {{"delivery.retention", "--retention", fv::text, "resume buffer in memory, e.g. 60s", ""},
       duration_key<std::chrono::seconds>([](config& c) -> auto& { return c.delivery.retention; }, 1s, 86400s)},
      {{"delivery.retention_max_bytes", "--retention-max-bytes", fv::text, "and at most this many bytes of it, e.g. 64MiB", ""},
       bytes_key([](config& c) -> auto& { return c.delivery.retention_max_bytes; })},
      {{"delivery.max_clients", "--max-clients", fv::integer, "clients past their handshake at most; more are refused (too_many_clients)", ""},
       uint_key([](config& c) -> auto& { return c.delivery.max_clients; }, 1, 4096)},
      {{"delivery.client_queue_bytes", "--client-queue", fv::text, "per-client bound, e.g. 1MiB", ""},
       bytes_key([](config& c) -> auto& { return c.delivery.client_queue_bytes; })},
      {{"delivery.stall_timeout", "--stall-timeout", fv::text, "drop a client that reads nothing this long", ""},
       duration_key<std::chrono::seconds>([](config& c) -> auto& { return c.delivery.stall_timeout; }, 1s, 3600s)},
      {{"delivery.handshake_timeout", "--handshake-timeout", fv::text, "the handshake must complete within this, e.g. 5s", ""},
       duration_key<std::chrono::seconds>([](config& c) -> auto& { return c.delivery.handshake_timeout; }, 1s, 600s)},
      {{"spool.directory", "--spool", fv::text, "write the session here (\"\" = no spool)", ""},
       path_key([](config& c) -> auto& { return c.spool.directory; })},
      {{"spool.rotate_bytes", "--rotate-bytes", fv::text, "a new spool file after this many bytes, e.g. 256MiB", ""},
       bytes_key([](config& c) -> auto& { return c.spool.rotate_bytes; })},
      {{"spool.rotate_interval", "--rotate-interval", fv::text, "a new spool file after this long, e.g. 1h", ""},
       duration_key<std::chrono::seconds>([](config& c) -> auto& { return c.spool.rotate_interval; }, 1s, 7 * 86400s)},
      {{"spool.flush_interval", "--flush-interval", fv::text, "buffered records are written this often, e.g. 1s", ""},
       duration_key<std::chrono::milliseconds>([](config& c) -> auto& { return c.spool.flush_interval; }, 1ms, 3600s)},
      {{"auth.token_file", "--token-file", fv::text, "pre-shared token (without one only loopback clients)", ""},
       path_key([](config& c) -> auto& { return c.auth.token_file; })},
      {{"log.level", "--log-level", fv::text, "trace, debug, info, warn, error, critical, off", ""}, log_level_key()},
      {{"log.file", "--log-file", fv::text, "log to this file (reopened on SIGHUP) instead of standard error", ""},
       path_key([](config& c) -> auto& { return c.log.file; })},
  };
  return table;
}

const key_row* find_key(std::string_view key) {
  for (const auto& r : key_table()) {
    if (r.info.key == key) return &r;
  }
  return nullptr;
}

std::string toml_string(std::string_view s) {
  std::string o = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') o += '\\';
    o += ch;
  }
  return o + "\"";
}

result<void> apply_table(const toml::table& table, const std::string& prefix, config& c) {
  for (const auto& [k, node] : table) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const auto* sub = node.as_table()) {
      if (!prefix.empty()) return key_error(key, "unexpected table (sections are one level deep)");
      if (auto r = apply_table(*sub, key, c); !r) return r;
      continue;
    }
    const key_row* row = find_key(key);
    if (row == nullptr) return key_error(key, "unknown setting");
    if (auto r = row->read(node, c); !r) return key_error(key, r.err().message);
  }
  return {};
}

}  // namespace

result<std::pair<std::uint16_t, std::uint16_t>> parse_vid_pid(std::string_view text) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 >= text.size()) {
    return make_error("'" + std::string(text) + "' is not VID:PID (hex, e.g. 1d50:6188)");
  }
  auto parse16 = [](std::string_view s, std::uint16_t& out) {
    if (s.size() > 4) return false;
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out, 16);
    return ec == std::errc{} && end == s.data() + s.size();
  };
  std::uint16_t vid = 0, pid = 0;
  if (!parse16(text.substr(0, colon), vid) || !parse16(text.substr(colon + 1), pid)) {
    return make_error("'" + std::string(text) + "' is not VID:PID (hex, e.g. 1d50:6188)");
  }
  return std::pair{vid, pid};
}

std::span<const config_key> config_keys() {
  static const std::vector<config_key> keys = [] {
    std::vector<config_key> k;
    for (const auto& r : key_table()) k.push_back(r.info);
    return k;
  }();
  return keys;
}

result<config> apply_overrides(const config& base, std::span<const key_override> overrides) {
  std::map<std::string, std::string> tables;  // table -> its overriding lines
  bool kind_given = false;
  std::string_view implied_kind;
  for (const auto& o : overrides) {
    const key_row* row = find_key(o.key);
    if (row == nullptr) return make_error("command line: " + o.key + ": unknown setting");
    if (o.key == "source.kind") kind_given = true;
    if (!row->info.implies_source.empty() && implied_kind.empty()) implied_kind = row->info.implies_source;
    const auto dot = o.key.find('.');
    const bool quoted = row->info.value == flag_value::text;
    tables[o.key.substr(0, dot)] += o.key.substr(dot + 1) + " = " + (quoted ? toml_string(o.value) : o.value) + "\n";
  }
  if (!kind_given && !implied_kind.empty()) tables["source"] += "kind = " + toml_string(implied_kind) + "\n";
  std::string text;
  for (const auto& [table, lines] : tables) text += "[" + table + "]\n" + lines;
  return parse_config(text, "command line", base);
}

result<config> parse_config(std::string_view toml_text, std::string_view origin) {
  return parse_config(toml_text, origin, config{});
}

result<config> parse_config(std::string_view toml_text, std::string_view origin, config c) {
  // Debian's toml++ is built with exceptions: a syntax error arrives as toml::parse_error.
  toml::table table;
  try {
    table = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << origin << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
        << e.description();
    return make_error(msg.str());
  }
  if (auto r = apply_table(table, "", c); !r) {
    return make_error(std::string(origin) + ": " + r.err().message);
  }
  return c;
}

result<void> validate(const config& c) {
  switch (c.source.kind) {
    case source_kind::replay:
      if (c.source.replay_path.empty()) return make_error("source.path: a replay source needs a recording");
      break;
    case source_kind::serial:
      if (c.source.serial_device.empty()) return make_error("source.device: a serial source needs a tty path");
      break;
    case source_kind::usb:
      break;
  }
  if (c.listen.metrics_port != 0 && c.listen.metrics_port == c.listen.port) {
    return make_error("listen.metrics_port: must differ from listen.port");
  }
  if (c.codec.sync_interval < c.codec.max_latency) {
    return make_error("codec.sync_interval: must be at least codec.max_latency");
  }
  return {};
}

session::pipeline_config pipeline_config_for(const codec_config& c) {
  session::pipeline_config pc;
  pc.error_bound_mm = c.error_bound_mm;
  pc.model_bounds = c.model_bounds;
  pc.max_latency = std::chrono::duration_cast<std::chrono::microseconds>(c.max_latency);
  pc.sync_interval = c.sync_interval;
  pc.batch_interval = std::chrono::duration_cast<std::chrono::microseconds>(c.batch_interval);
  if (pc.batch_interval.count() == 0) pc.batch_max_samples = k_auto_batch_samples;
  return pc;
}

}  // namespace knotstream::daemon
