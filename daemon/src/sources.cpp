#include "knotstream/daemon/sources.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "knotstream/drivers/source_spec.hpp"

namespace knotstream::daemon {

std::unique_ptr<drivers::frame_source> make_source(const source_config& c) {
  // One way of building sources: the drivers' source_spec, filled from the daemon's keys.
  if (c.kind != source_kind::replay && c.device_rate_hz != 0 && (c.device_rate_hz < 60 || c.device_rate_hz > 1000))
    throw std::invalid_argument("source.device_rate_hz: " + std::to_string(c.device_rate_hz) +
                                " Hz is outside 60-1000 Hz (0 keeps the device's rate)");
  drivers::source_spec spec;
  spec.device.rate_hz = static_cast<std::uint16_t>(std::lround(c.device_rate_hz));
  switch (c.kind) {
    case source_kind::replay:
      spec.type = drivers::source_spec::kind::replay;
      spec.recording = c.replay_path;
      spec.replay = drivers::replay_options{c.replay_rate_hz, c.replay_paced, c.replay_loop};
      break;
    case source_kind::serial:
      spec.type = drivers::source_spec::kind::serial;
      spec.serial = drivers::serial_options{c.serial_device.string(), c.serial_baud};
      break;
    case source_kind::usb:
      spec.type = drivers::source_spec::kind::usb;
      spec.usb.vendor_id = c.usb_vid;
      spec.usb.product_id = c.usb_pid;
      spec.usb.serial = c.usb_serial;
      break;
  }
  return drivers::make_source(spec);
}

std::optional<session::source_identity> identity_of(const drivers::frame_source& s) {
  const auto id = s.identity();
  if (!id) return std::nullopt;
  session::source_identity out;
  out.labels = id->labels;
  out.rate_hz = id->rate_hz;
  out.device_model = id->model + (id->firmware.empty() ? "" : " fw " + id->firmware);
  out.device_serial = id->serial;
  out.kinds = id->kinds;
  out.units = id->units;
  return out;
}

}  // namespace knotstream::daemon
