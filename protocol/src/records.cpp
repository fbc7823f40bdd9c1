#include "knotstream/protocol/records.hpp"

#include <cmath>
#include <cstring>
#include <type_traits>

#include "validate.hpp"

namespace knotstream::protocol {
namespace {

template <class... F>
struct overloaded : F... {
  using F::operator()...;
};
template <class... F>
overloaded(F...) -> overloaded<F...>;

template <class T>
constexpr record_type type_for();
template <> constexpr record_type type_for<challenge>() { return record_type::challenge; }
template <> constexpr record_type type_for<hello>() { return record_type::hello; }
template <> constexpr record_type type_for<welcome>() { return record_type::welcome; }
template <> constexpr record_type type_for<subscribe>() { return record_type::subscribe; }
template <> constexpr record_type type_for<resume>() { return record_type::resume; }
template <> constexpr record_type type_for<ping>() { return record_type::ping; }
template <> constexpr record_type type_for<pong>() { return record_type::pong; }
template <> constexpr record_type type_for<heartbeat>() { return record_type::heartbeat; }
template <> constexpr record_type type_for<error_record>() { return record_type::error; }
template <> constexpr record_type type_for<end>() { return record_type::end; }
template <> constexpr record_type type_for<stats_request>() { return record_type::stats_request; }
template <> constexpr record_type type_for<stats>() { return record_type::stats; }
template <> constexpr record_type type_for<sync_request>() { return record_type::sync_request; }
template <> constexpr record_type type_for<descriptor>() { return record_type::descriptor; }
template <> constexpr record_type type_for<knots>() { return record_type::knots; }
template <> constexpr record_type type_for<sync>() { return record_type::sync; }
template <> constexpr record_type type_for<gap>() { return record_type::gap; }
template <> constexpr record_type type_for<drop>() { return record_type::drop; }
template <> constexpr record_type type_for<skip>() { return record_type::skip; }
template <> constexpr record_type type_for<time_sync>() { return record_type::time; }
template <> constexpr record_type type_for<device_event>() { return record_type::device_event; }
template <> constexpr record_type type_for<parameters>() { return record_type::parameters; }
template <> constexpr record_type type_for<analog_setup>() { return record_type::analog_setup; }
template <> constexpr record_type type_for<analog>() { return record_type::analog; }
template <> constexpr record_type type_for<index>() { return record_type::index; }

result<void> fail(const char* what) { return make_error(what); }

bool bad_version_range(std::uint16_t lo, std::uint16_t hi) { return lo == 0 || lo > hi; }
bool bad_proof(const bytes& p) { return !p.empty() && p.size() != k_proof_size; }
bool bad_role(role r) { return r != role::viewer && r != role::recorder && r != role::control; }
bool bad_delivery(delivery d) { return d != delivery::record && d != delivery::live; }

result<void> check_patterns(const std::vector<std::string>& patterns) {
  if (patterns.size() > k_max_patterns) return fail("too many channel patterns");
  for (const auto& p : patterns)
    if (p.size() > 255) return fail("channel pattern longer than 255 bytes");
  return {};
}

}  // namespace

const char* to_string(record_type type) noexcept {
  switch (type) {
    case record_type::challenge: return "CHALLENGE";
    case record_type::hello: return "HELLO";
    case record_type::welcome: return "WELCOME";
    case record_type::subscribe: return "SUBSCRIBE";
    case record_type::resume: return "RESUME";
    case record_type::ping: return "PING";
    case record_type::pong: return "PONG";
    case record_type::heartbeat: return "HEARTBEAT";
    case record_type::error: return "ERROR";
    case record_type::end: return "END";
    case record_type::stats_request: return "STATS_REQUEST";
    case record_type::stats: return "STATS";
    case record_type::sync_request: return "SYNC_REQUEST";
    case record_type::descriptor: return "DESCRIPTOR";
    case record_type::knots: return "KNOTS";
    case record_type::sync: return "SYNC";
    case record_type::gap: return "GAP";
    case record_type::drop: return "DROP";
    case record_type::skip: return "SKIP";
    case record_type::time: return "TIME";
    case record_type::device_event: return "DEVICE_EVENT";
    case record_type::parameters: return "PARAMETERS";
    case record_type::analog_setup: return "ANALOG_SETUP";
    case record_type::analog: return "ANALOG";
    case record_type::index: return "INDEX";
  }
  return "UNKNOWN";
}

record_type type_of(const message& m) noexcept {
  return std::visit(
      [](const auto& v) -> record_type {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, unknown_record>) {
          return static_cast<record_type>(v.type);
        } else {
          return type_for<T>();
        }
      },
      m);
}

bool is_session_record(record_type type) noexcept {
  switch (type) {
    case record_type::end:
    case record_type::descriptor:
    case record_type::knots:
    case record_type::sync:
    case record_type::gap:
    case record_type::drop:
    case record_type::time:
    case record_type::device_event:
    case record_type::parameters:
    case record_type::analog_setup:
    case record_type::analog: return true;
    default: return false;
  }
}

std::optional<std::uint64_t> session_seq(const message& m) noexcept {
  return std::visit(
      [](const auto& v) -> std::optional<std::uint64_t> {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, end> || std::is_same_v<T, descriptor> ||
                      std::is_same_v<T, knots> || std::is_same_v<T, sync> ||
                      std::is_same_v<T, gap> || std::is_same_v<T, drop> ||
                      std::is_same_v<T, time_sync> || std::is_same_v<T, device_event> ||
                      std::is_same_v<T, parameters> || std::is_same_v<T, analog_setup> ||
                      std::is_same_v<T, analog>) {
          return v.seq;
        } else {
          return std::nullopt;
        }
      },
      m);
}

bool operator==(const analog& a, const analog& b) noexcept {
  return a.seq == b.seq && a.frame_begin == b.frame_begin && a.frame_end == b.frame_end &&
         a.channel_count == b.channel_count && a.stored.size() == b.stored.size() &&
         (a.stored.empty() || std::memcmp(a.stored.data(), b.stored.data(), a.stored.size() * sizeof(float)) == 0);
}

namespace detail {

result<void> validate_fields(const message& m) {
  return std::visit(
      overloaded{
          [](const challenge& v) -> result<void> {
            if (bad_version_range(v.min_version, v.max_version)) return fail("invalid version range");
            if (v.server_name.size() > 255) return fail("server name longer than 255 bytes");
            return {};
          },
          [](const hello& v) -> result<void> {
            if (bad_version_range(v.min_version, v.max_version)) return fail("invalid version range");
            if (bad_role(v.client_role)) return fail("unknown role");
            if (v.client_name.size() > 255) return fail("client name longer than 255 bytes");
            if (bad_proof(v.proof)) return fail("proof must be empty or 32 bytes");
            return {};
          },
          [](const welcome& v) -> result<void> {
            if (v.version == 0) return fail("version 0");
            if (bad_proof(v.proof)) return fail("proof must be empty or 32 bytes");
            return {};
          },
          [](const subscribe& v) -> result<void> {
            if (bad_delivery(v.delivery_class)) return fail("unknown delivery class");
            return check_patterns(v.patterns);
          },
          [](const resume& v) -> result<void> {
            if (bad_delivery(v.delivery_class)) return fail("unknown delivery class");
            return check_patterns(v.patterns);
          },
          [](const ping&) -> result<void> { return {}; },
          [](const pong&) -> result<void> { return {}; },
          [](const heartbeat&) -> result<void> { return {}; },
          [](const error_record& v) -> result<void> {
            if (v.message.size() > k_max_text_length) return fail("error text longer than 1024 bytes");
            return {};
          },
          [](const end& v) -> result<void> {
            if (v.reason != end_reason::shutdown && v.reason != end_reason::source_ended &&
                v.reason != end_reason::error)
              return fail("unknown end reason");
            return {};
          },
          [](const stats_request&) -> result<void> { return {}; },
          [](const sync_request&) -> result<void> { return {}; },
          [](const stats& v) -> result<void> {
            if (v.entries.size() > k_max_stats_entries) return fail("too many stats entries");
            for (const auto& e : v.entries) {
              if (e.name.size() > 255) return fail("stats name longer than 255 bytes");
              if (std::isnan(e.value)) return fail("stats value is NaN");
            }
            return {};
          },
          [](const descriptor& v) -> result<void> {
            if (!std::isfinite(v.rate_hz) || v.rate_hz <= 0) return fail("frame rate must be finite and > 0");
            if (!std::isfinite(v.error_bound_mm) || v.error_bound_mm < 0)
              return fail("error bound must be finite and >= 0");
            if (v.position_units == units::millimetres) {
              if (!v.channels.empty()) return fail("a channel table needs units = 2 (per channel)");
            } else if (v.position_units == units::per_channel) {
              if (v.channels.size() != v.labels.size()) return fail("channel table does not have one entry per label");
              if (v.channels.empty()) return fail("a channel table needs at least one channel");
              for (const auto& c : v.channels) {
                if (c.unit.size() > 255) return fail("channel unit longer than 255 bytes");
                if (!std::isfinite(c.error_bound) || c.error_bound < 0)
                  return fail("channel error bound must be finite and >= 0");
                if (c.scale_exponent < -64 || c.scale_exponent > 64)
                  return fail("channel scale exponent outside [-64, 64]");
              }
            } else {
              return fail("unknown units");
            }
            if (v.device_model.size() > 255 || v.device_serial.size() > 255)
              return fail("device identity longer than 255 bytes");
            if (v.labels.size() > 65535) return fail("more than 65535 channels");
            for (const auto& l : v.labels)
              if (l.size() > 255) return fail("channel label longer than 255 bytes");
            return {};
          },
          [](const knots& v) -> result<void> {
            if (v.frame_begin > v.frame_end) return fail("knots frame range reversed");
            return {};
          },
          [](const sync&) -> result<void> { return {}; },
          [](const gap& v) -> result<void> {
            if (v.frame_begin >= v.frame_end) return fail("gap frame range empty or reversed");
            return {};
          },
          [](const drop& v) -> result<void> {
            if (v.frame_begin >= v.frame_end) return fail("drop frame range empty or reversed");
            if (v.reason != drop_reason::device_reported && v.reason != drop_reason::counter_jump &&
                v.reason != drop_reason::host_overflow)
              return fail("unknown drop reason");
            return {};
          },
          [](const skip& v) -> result<void> {
            if (v.seq_begin >= v.seq_end) return fail("skip range empty or reversed");
            if (v.reason != skip_reason::live_policy && v.reason != skip_reason::expired &&
                v.reason != skip_reason::late_join)
              return fail("unknown skip reason");
            return {};
          },
          [](const time_sync&) -> result<void> { return {}; },
          [](const device_event& v) -> result<void> {
            if (v.kind != device_event_kind::connected && v.kind != device_event_kind::disconnected &&
                v.kind != device_event_kind::error)
              return fail("unknown device event kind");
            if (v.text.size() > k_max_text_length) return fail("device event text longer than 1024 bytes");
            return {};
          },
          [](const parameters& v) -> result<void> {
            if (v.format == 0) return fail("PARAMETERS format 0");
            if (v.section.empty()) return fail("PARAMETERS section is empty");
            if (v.section.size() > k_max_parameters_size) return fail("PARAMETERS section longer than 16 MiB");
            return {};
          },
          [](const analog_setup& v) -> result<void> {
            if (!std::isfinite(v.rate_hz) || v.rate_hz <= 0) return fail("analog rate must be finite and > 0");
            if (v.samples_per_frame < 1 || v.samples_per_frame > 65535)
              return fail("analog samples per frame outside [1, 65535]");
            if (!std::isfinite(v.general_scale)) return fail("analog general scale is not finite");
            if (v.channels.empty() || v.channels.size() > 65535) return fail("analog channel count outside [1, 65535]");
            for (const auto& c : v.channels) {
              if (c.label.size() > 255 || c.description.size() > 255 || c.unit.size() > 255)
                return fail("analog channel text longer than 255 bytes");
              if (!std::isfinite(c.scale) || !std::isfinite(c.offset))
                return fail("analog channel scale and offset must be finite");
            }
            return {};
          },
          [](const analog& v) -> result<void> {
            if (v.frame_begin >= v.frame_end) return fail("analog frame range empty or reversed");
            if (v.frame_end - v.frame_begin > 0xFFFFFFFFu) return fail("analog frame range longer than 2^32 - 1 frames");
            if (v.channel_count == 0) return fail("analog channel count 0");
            if (v.stored.size() > k_max_analog_values) return fail("more than 16 Mi analog values in one record");
            // Whole samples of every channel, the same number for each frame (the setup's count
            // per frame is checked by the session rules).
            if (v.stored.empty() || v.stored.size() % v.channel_count != 0 ||
                (v.stored.size() / v.channel_count) % (v.frame_end - v.frame_begin) != 0)
              return fail("analog value count is not frames x samples x channels");
            return {};
          },
          [](const index&) -> result<void> { return {}; },
          [](const unknown_record& v) -> result<void> {
            switch (static_cast<record_type>(v.type)) {
              case record_type::challenge: case record_type::hello: case record_type::welcome:
              case record_type::subscribe: case record_type::resume: case record_type::ping:
              case record_type::pong: case record_type::heartbeat: case record_type::error:
              case record_type::end: case record_type::stats_request: case record_type::stats:
              case record_type::sync_request: case record_type::descriptor: case record_type::knots:
              case record_type::sync: case record_type::gap: case record_type::drop:
              case record_type::skip: case record_type::time: case record_type::device_event:
              case record_type::parameters: case record_type::analog_setup: case record_type::analog:
              case record_type::index: return fail("unknown_record with a known type");
            }
            return {};
          },
      },
      m);
}

}  // namespace detail
}  // namespace knotstream::protocol
