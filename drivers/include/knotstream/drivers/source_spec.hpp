#pragma once
/// \file
/// source_spec: one string that names a frame source, for configuration files and command lines.
///
///   serial:/dev/ttyUSB0?baud=921600&rate=240
///   usb:1d50:6188?rate=1000&transfers=4          usb:1d50:6188/SERIAL123
///   replay:/data/walk.c3d?rate=1000&loop=1&paced=0      replay:/spool/session.ksr?paced=0
///
/// Options: serial — baud (default 921600), rate; usb — rate, transfers, transfer_size,
/// interface, hotplug (0/1, default 1: reconnect on libusb hotplug arrivals where supported, else
/// poll); replay — rate (0: the recording's), loop (0/1), paced (0/1). `rate` of a device is the
/// rate to set (60…1000; absent: keep the device's). A replay FILE is a C3D, TRC or knotstream
/// recording (.ksr), recognised by its content.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "knotstream/core/result.hpp"
#include "knotstream/drivers/device_source.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/drivers/replay_source.hpp"
#include "knotstream/drivers/serial_link.hpp"
#include "knotstream/drivers/usb_link.hpp"

namespace knotstream::drivers {

/// A parsed source description.
struct source_spec {
  enum class kind : std::uint8_t { serial = 0, usb = 1, replay = 2 };
  kind type = kind::serial;
  serial_options serial;
  usb_options usb;
  std::filesystem::path recording;
  replay_options replay;
  device_options device;
};

/// Parse a source string; the error says what is wrong and shows the accepted forms. Pure.
result<source_spec> parse_source_spec(std::string_view text);

/// Build the source (not started). Throws std::runtime_error when it cannot be built at all
/// (a recording that does not load, libusb that does not initialise).
std::unique_ptr<frame_source> make_source(const source_spec& spec);

}  // namespace knotstream::drivers
