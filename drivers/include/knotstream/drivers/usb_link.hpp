#pragma once
/// \file
/// usb_link: a byte_link over libusb-1.0 bulk endpoints — matched by VID:PID (and optionally the
/// serial number), kernel driver auto-detached, the interface claimed, several bulk-IN transfers
/// kept in flight on the link's own libusb event thread. An unplug reads as "gone". Where libusb
/// has hotplug (LIBUSB_CAP_HAS_HOTPLUG) the link registers for arrivals of its VID:PID and tells
/// device_source (byte_link::watch_arrivals), which reopens at once; elsewhere, or with
/// usb_options::hotplug off, device_source polls for the device (reopen with backoff).

#include <cstdint>
#include <memory>
#include <string>

#include "knotstream/drivers/byte_link.hpp"

namespace knotstream::drivers {

struct usb_options {
  std::uint16_t vendor_id = 0x1d50;
  std::uint16_t product_id = 0x6188;
  std::string serial;                  ///< match this serial-number string too (empty: any)
  int interface_number = 0;
  int transfers_in_flight = 4;         ///< bulk-IN transfers submitted at once
  int transfer_size = 16384;           ///< bytes per bulk-IN transfer
  bool hotplug = true;                 ///< reconnect on libusb hotplug arrivals where libusb supports
                                       ///< them (false: poll for the device with backoff)
};

/// A USB byte_link. Throws std::runtime_error when libusb cannot be initialised at all.
[[nodiscard]] std::unique_ptr<byte_link> make_usb_link(usb_options options);

/// "1d50:6188" (and " serial X" when set).
[[nodiscard]] std::string describe_match(const usb_options& options);

}  // namespace knotstream::drivers
