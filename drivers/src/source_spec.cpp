#include "knotstream/drivers/source_spec.hpp"

#include <charconv>
#include <optional>
#include <stdexcept>
#include <map>

namespace knotstream::drivers {

namespace {

constexpr const char* k_forms =
    "expected serial:/dev/ttyX[?baud=N&rate=HZ], usb:VVVV:PPPP[/SERIAL][?rate=HZ&transfers=N&transfer_size=N"
    "&interface=N&hotplug=0|1] or replay:FILE[?rate=HZ&loop=0|1&paced=0|1] (FILE: .c3d, .trc or .ksr)";

result<std::uint64_t> number(std::string_view key, std::string_view v, int base = 10) {
  std::uint64_t out = 0;
  const auto* end = v.data() + v.size();
  const auto r = std::from_chars(v.data(), end, out, base);
  if (r.ec != std::errc{} || r.ptr != end || v.empty())
    return make_error("source option " + std::string(key) + "=" + std::string(v) + " is not a number");
  return out;
}

}  // namespace

result<source_spec> parse_source_spec(std::string_view text) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos) return make_error("source \"" + std::string(text) + "\": " + k_forms);
  const std::string_view scheme = text.substr(0, colon);
  std::string_view rest = text.substr(colon + 1);
  std::map<std::string, std::string, std::less<>> opts;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    std::string_view query = rest.substr(q + 1);
    rest = rest.substr(0, q);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view item = query.substr(0, amp);
      const auto eq = item.find('=');
      if (eq == std::string_view::npos || eq == 0)
        return make_error("source option \"" + std::string(item) + "\" is not key=value");
      opts.emplace(std::string(item.substr(0, eq)), std::string(item.substr(eq + 1)));
      query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    }
  }
  source_spec s;
  auto take = [&](const char* key) -> std::optional<std::string> {
    auto it = opts.find(key);
    if (it == opts.end()) return std::nullopt;
    std::string v = it->second;
    opts.erase(it);
    return v;
  };
  auto take_number = [&](const char* key, std::uint64_t lo, std::uint64_t hi, std::uint64_t& out) -> result<void> {
    auto v = take(key);
    if (!v) return {};
    auto n = number(key, *v);
    if (!n) return n.err();
    if (*n < lo || *n > hi)
      return make_error("source option " + std::string(key) + "=" + *v + " is outside " + std::to_string(lo) + "-" +
                        std::to_string(hi));
    out = *n;
    return {};
  };
  auto device_rate = [&]() -> result<void> {
    std::uint64_t rate = 0;
    if (auto r = take_number("rate", 60, 1000, rate); !r) return r;
    s.device.rate_hz = static_cast<std::uint16_t>(rate);
    return {};
  };

  if (scheme == "serial") {
    s.type = source_spec::kind::serial;
    if (rest.empty()) return make_error("serial source without a tty path: " + std::string(k_forms));
    s.serial.path = std::string(rest);
    std::uint64_t baud = s.serial.baud;
    if (auto r = take_number("baud", 50, 100'000'000, baud); !r) return r.err();
    s.serial.baud = static_cast<std::uint32_t>(baud);
    if (auto r = device_rate(); !r) return r.err();
  } else if (scheme == "usb") {
    s.type = source_spec::kind::usb;
    std::string_view ids = rest;
    if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
      s.usb.serial = std::string(rest.substr(slash + 1));
      ids = rest.substr(0, slash);
    }
    const auto c = ids.find(':');
    if (c == std::string_view::npos) return make_error("usb source needs VID:PID in hex: " + std::string(k_forms));
    auto vid = number("vendor id", ids.substr(0, c), 16);
    auto pid = number("product id", ids.substr(c + 1), 16);
    if (!vid) return vid.err();
    if (!pid) return pid.err();
    if (*vid > 0xFFFF || *pid > 0xFFFF) return make_error("usb VID:PID " + std::string(ids) + " is not two 16-bit hex numbers");
    s.usb.vendor_id = static_cast<std::uint16_t>(*vid);
    s.usb.product_id = static_cast<std::uint16_t>(*pid);
    std::uint64_t transfers = std::uint64_t(s.usb.transfers_in_flight), size = std::uint64_t(s.usb.transfer_size),
                  iface = std::uint64_t(s.usb.interface_number);
    if (auto r = take_number("transfers", 1, 64, transfers); !r) return r.err();
    if (auto r = take_number("transfer_size", 64, 1 << 20, size); !r) return r.err();
    if (auto r = take_number("interface", 0, 255, iface); !r) return r.err();
    std::uint64_t hotplug = s.usb.hotplug ? 1 : 0;
    if (auto r = take_number("hotplug", 0, 1, hotplug); !r) return r.err();
    s.usb.hotplug = hotplug != 0;
    s.usb.transfers_in_flight = static_cast<int>(transfers);
    s.usb.transfer_size = static_cast<int>(size);
    s.usb.interface_number = static_cast<int>(iface);
    if (auto r = device_rate(); !r) return r.err();
  } else if (scheme == "replay") {
    s.type = source_spec::kind::replay;
    if (rest.empty()) return make_error("replay source without a file: " + std::string(k_forms));
    s.recording = std::string(rest);
    std::uint64_t rate = 0, loop = 0, paced = 1;
    if (auto r = take_number("rate", 0, 1000, rate); !r) return r.err();
    if (auto r = take_number("loop", 0, 1, loop); !r) return r.err();
    if (auto r = take_number("paced", 0, 1, paced); !r) return r.err();
    s.replay.rate_hz = static_cast<double>(rate);
    s.replay.loop = loop != 0;
    s.replay.paced = paced != 0;
  } else {
    return make_error("unknown source kind \"" + std::string(scheme) + "\": " + k_forms);
  }
  if (!opts.empty()) return make_error("unknown source option \"" + opts.begin()->first + "\" for " + std::string(scheme));
  return s;
}

std::unique_ptr<frame_source> make_source(const source_spec& spec) {
  switch (spec.type) {
    case source_spec::kind::serial:
      return std::make_unique<device_source>(make_serial_link(spec.serial), spec.device);
    case source_spec::kind::usb:
      return std::make_unique<device_source>(make_usb_link(spec.usb), spec.device);
    case source_spec::kind::replay:
      return replay_source::from_file(spec.recording, spec.replay);
  }
  throw std::runtime_error("unknown source kind");
}

}  // namespace knotstream::drivers
