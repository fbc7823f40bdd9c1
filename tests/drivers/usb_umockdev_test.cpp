// The real libusb code of usb_link against an emulated USB device: umockdev provides the sysfs
// entry and device node, and the ioctl handler below answers usbdevfs (URB submit / reap /
// discard) with the emulator's device model behind the bulk endpoints. Run under
// umockdev-wrapper (LD_PRELOAD of libumockdev-preload).
#include <gtest/gtest.h>

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>
#include <deque>
#include <mutex>

#include "knotstream/drivers/device_source.hpp"
#include "knotstream/drivers/usb_link.hpp"
#include "knotstream/packets/messages.hpp"
#include "knotstream/sim/device_model.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
namespace kp = knotstream::packets;
namespace ks = knotstream::sim;

namespace {

constexpr const char* k_usb_serial = "KS-USB-42";

// Device 1d50:6188 with serial-number string 3, one configuration, interface 0 (vendor class) with
// bulk IN 0x81 and bulk OUT 0x02 of 512 bytes: the layout docs/device.md §5 describes. Plugged
// into port 1-1 of bus 1 with device number `devnum` (a re-plug gets a new number).
std::string device_description(int devnum) {
  char n[4];
  std::snprintf(n, sizeof n, "%03d", devnum);
  return std::string(R"(P: /devices/usb1/1-1
N: bus/usb/001/)") + n + R"(
E: SUBSYSTEM=usb
E: DRIVER=usb
E: BUSNUM=001
E: DEVNUM=)" + n + R"(
E: DEVNAME=/dev/bus/usb/001/)" + n + R"(
E: DEVTYPE=usb_device
A: bConfigurationValue=1\n
A: busnum=1\n
A: devnum=)" + std::to_string(devnum) + R"(\n
A: speed=480\n
H: descriptors=1201000200000040501d88610001000003010902200001010080320904000002ff0000000705810200020007050202000200
)";
}
constexpr const char* k_sysfs_path = "/sys/devices/usb1/1-1";

/// The emulated device: the sim's device model behind two bulk endpoints. Called on umockdev's
/// ioctl thread; the test thread only flips `unplugged` — everything under one mutex.
class usb_device_emulator {
 public:
  explicit usb_device_emulator(ks::device_model model) : model_(std::move(model)) {}

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<usb_device_emulator*>(self)->handle(client) ? TRUE : FALSE;
  }

  void unplug(std::size_t frames_lost) {
    std::lock_guard lock(mutex_);
    unplugged_ = true;
    pending_.clear();  // the frame in the middle of a transfer is cut
    for (std::size_t i = 0; i < frames_lost && model_.streaming(); ++i) {
      std::vector<std::uint8_t> lost;
      model_.emit_next(lost);
    }
  }
  void replug() {
    std::lock_guard lock(mutex_);
    unplugged_ = false;
  }
  std::uint64_t in_urbs_completed() {
    std::lock_guard lock(mutex_);
    return in_completed_;
  }
  std::uint64_t out_bytes() {
    std::lock_guard lock(mutex_);
    return out_bytes_;
  }
  std::uint64_t detach_claims() {
    std::lock_guard lock(mutex_);
    return detach_claims_;
  }
  std::uint64_t plain_claims() {
    std::lock_guard lock(mutex_);
    return plain_claims_;
  }
  std::uint64_t reattaches() {
    std::lock_guard lock(mutex_);
    return reattaches_;
  }

 private:
  bool handle(UMockdevIoctlClient* client) {
    std::lock_guard lock(mutex_);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        const guint32 caps = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                             USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof caps);
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      }
      case USBDEVFS_GETDRIVER:  // no kernel driver bound
        umockdev_ioctl_client_complete(client, -1, ENODATA);
        return true;
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_DISCONNECT_CLAIM:
        // DISCONNECT_CLAIM is libusb's auto-detach: detach a kernel driver and claim at once.
        ++(request == USBDEVFS_DISCONNECT_CLAIM ? detach_claims_ : plain_claims_);
        umockdev_ioctl_client_complete(client, unplugged_ ? -1 : 0, unplugged_ ? ENODEV : 0);
        return true;
      case USBDEVFS_IOCTL:  // after release, auto-detach gives the interface back to the kernel
        ++reattaches_;
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      case USBDEVFS_SUBMITURB: return submit(client, arg);
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: return reap(client, arg);
      case USBDEVFS_DISCARDURB: {
        const auto addr = reinterpret_cast<gulong>(*static_cast<void**>(static_cast<void*>(arg->data)));
        for (auto it = flying_in_.begin(); it != flying_in_.end(); ++it) {
          if ((*it)->client_addr != addr) continue;
          discarded_.push_back(*it);
          flying_in_.erase(it);
          umockdev_ioctl_client_complete(client, 0, 0);
          return true;
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return true;
      }
      default:
        return false;
    }
  }

  bool submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    if (unplugged_) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return true;
    }
    UMockdevIoctlData* urb_data = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
    if (urb->type == USBDEVFS_URB_TYPE_CONTROL) return control(client, urb_data, urb);
    if (urb->type != USBDEVFS_URB_TYPE_BULK) {
      umockdev_ioctl_data_unref(urb_data);
      umockdev_ioctl_client_complete(client, -1, EPIPE);
      return true;
    }
    if (urb->endpoint == 0x81) {
      flying_in_.push_back(urb_data);
    } else if (urb->endpoint == 0x02) {
      UMockdevIoctlData* buf =
          umockdev_ioctl_data_resolve(urb_data, offsetof(usbdevfs_urb, buffer), std::size_t(urb->buffer_length), nullptr);
      model_.receive(std::span(buf->data, std::size_t(buf->data_len)), 0, pending_);
      out_bytes_ += std::size_t(buf->data_len);
      umockdev_ioctl_data_unref(buf);
      urb->actual_length = urb->buffer_length;
      urb->status = 0;
      done_out_.push_back(urb_data);
    } else {
      umockdev_ioctl_data_unref(urb_data);
      umockdev_ioctl_client_complete(client, -1, EINVAL);
      return true;
    }
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }

  // GET_DESCRIPTOR(string) only: the language list and the serial number, as UTF-16LE.
  bool control(UMockdevIoctlClient* client, UMockdevIoctlData* urb_data, usbdevfs_urb* urb) {
    auto* buf = static_cast<std::uint8_t*>(urb->buffer);  // same address space
    const std::uint8_t request = buf[1];
    const std::uint16_t value = static_cast<std::uint16_t>(buf[2] | (buf[3] << 8));
    const std::size_t length = std::size_t(buf[6] | (buf[7] << 8));
    std::vector<std::uint8_t> reply;
    if (request == 0x06 && value == 0x0300) {
      reply = {4, 3, 0x09, 0x04};
    } else if (request == 0x06 && value == 0x0303) {
      reply = {0, 3};
      for (const char* c = k_usb_serial; *c; ++c) reply.insert(reply.end(), {static_cast<std::uint8_t>(*c), 0});
      reply[0] = static_cast<std::uint8_t>(reply.size());
    } else {
      umockdev_ioctl_data_unref(urb_data);
      umockdev_ioctl_client_complete(client, -1, EPIPE);
      return true;
    }
    const std::size_t n = std::min(reply.size(), length);
    std::copy_n(reply.begin(), n, buf + 8);
    urb->actual_length = static_cast<int>(n);
    urb->status = 0;
    done_out_.push_back(urb_data);
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }

  void hand_back(UMockdevIoctlClient* client, UMockdevIoctlData* arg, UMockdevIoctlData* urb_data) {
    UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), nullptr);
    umockdev_ioctl_data_set_ptr(ptr, 0, urb_data);
    umockdev_ioctl_data_unref(ptr);
    umockdev_ioctl_data_unref(urb_data);
    umockdev_ioctl_client_complete(client, 0, 0);
  }

  bool reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    if (!discarded_.empty()) {
      UMockdevIoctlData* u = discarded_.front();
      discarded_.pop_front();
      reinterpret_cast<usbdevfs_urb*>(u->data)->status = -ENOENT;
      hand_back(client, arg, u);
      return true;
    }
    if (!done_out_.empty()) {
      UMockdevIoctlData* u = done_out_.front();
      done_out_.pop_front();
      hand_back(client, arg, u);
      return true;
    }
    if (!flying_in_.empty() && unplugged_) {
      UMockdevIoctlData* u = flying_in_.front();
      flying_in_.pop_front();
      auto* urb = reinterpret_cast<usbdevfs_urb*>(u->data);
      urb->status = -ENODEV;
      urb->actual_length = 0;
      hand_back(client, arg, u);
      return true;
    }
    if (!flying_in_.empty()) {
      while (model_.streaming() && pending_.size() < 8192) model_.emit_next(pending_);
      if (!pending_.empty()) {
        UMockdevIoctlData* u = flying_in_.front();
        flying_in_.pop_front();
        auto* urb = reinterpret_cast<usbdevfs_urb*>(u->data);
        const std::size_t n = std::min<std::size_t>(std::size_t(urb->buffer_length), pending_.size());
        // Same address space: the client's buffer pointer is valid here.
        std::copy_n(pending_.begin(), n, static_cast<std::uint8_t*>(urb->buffer));
        pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
        urb->actual_length = static_cast<int>(n);
        urb->status = 0;
        ++in_completed_;
        hand_back(client, arg, u);
        return true;
      }
    }
    umockdev_ioctl_client_complete(client, -1, EAGAIN);
    return true;
  }

  std::mutex mutex_;
  ks::device_model model_;
  std::vector<std::uint8_t> pending_;  // device → host bytes not yet in a transfer
  std::deque<UMockdevIoctlData*> flying_in_, done_out_, discarded_;
  bool unplugged_ = false;
  std::uint64_t in_completed_ = 0, out_bytes_ = 0, detach_claims_ = 0, plain_claims_ = 0, reattaches_ = 0;
};

/// A umockdev testbed holding the emulated device.
class testbed {
 public:
  explicit testbed(usb_device_emulator& emu) : emu_(emu) {
    bed_ = umockdev_testbed_new();
    plug_in(2);
  }
  ~testbed() {
    for (auto*& h : handlers_) g_clear_object(&h);
    g_clear_object(&bed_);
  }
  /// Take the device out of sysfs and /dev with a "remove" uevent, as the kernel does on unplug.
  void remove_device() {
    umockdev_testbed_uevent(bed_, k_sysfs_path, "remove");
    umockdev_testbed_remove_device(bed_, k_sysfs_path);
  }
  /// Plug the device (back) in with device number `devnum`; `announce`: send the "add" uevent
  /// that udev (and libusb's hotplug monitor) listens to.
  void plug_in(int devnum, bool announce = false) {
    UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
    g_signal_connect_after(handler, "handle-ioctl", G_CALLBACK(&usb_device_emulator::on_ioctl), &emu_);
    handlers_.push_back(handler);
    GError* error = nullptr;
    char node[32];
    std::snprintf(node, sizeof node, "/dev/bus/usb/001/%03d", devnum);
    if (!umockdev_testbed_attach_ioctl(bed_, node, handler, &error)) {
      ADD_FAILURE() << "attach_ioctl: " << (error ? error->message : "?");
      g_clear_error(&error);
    }
    if (!umockdev_testbed_add_from_string(bed_, device_description(devnum).c_str(), &error)) {
      ADD_FAILURE() << "add device: " << (error ? error->message : "?");
      g_clear_error(&error);
    }
    if (announce) umockdev_testbed_uevent(bed_, k_sysfs_path, "add");
  }

 private:
  usb_device_emulator& emu_;
  UMockdevTestbed* bed_ = nullptr;
  std::vector<UMockdevIoctlBase*> handlers_;
};

knotstream::trajectory recording() { return knotstream::test::bundled_trajectory(); }

kd::device_options fast_options() {
  kd::device_options o;
  o.backoff_min = std::chrono::milliseconds(20);
  o.backoff_max = std::chrono::milliseconds(100);
  o.read_timeout = std::chrono::milliseconds(20);
  return o;
}

void expect_frames_equal_recording(const knotstream::test::recording_sink& sink, const knotstream::trajectory& rec) {
  ASSERT_FALSE(sink.frames.empty());
  for (const auto& fr : sink.frames) {
    const auto f = static_cast<std::size_t>(fr.counter % rec.frames);
    ASSERT_EQ(fr.marker_count(), rec.marker_count());
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      ASSERT_EQ(fr.valid(m), rec.is_valid(f, m)) << fr.counter << ' ' << m;
      if (!rec.is_valid(f, m)) continue;
      ASSERT_EQ(fr.positions_mm[m].x, *kp::representable(rec.at(f, m).x, kp::encoding::int32_centi_mm));
      ASSERT_EQ(fr.positions_mm[m].y, *kp::representable(rec.at(f, m).y, kp::encoding::int32_centi_mm));
      ASSERT_EQ(fr.positions_mm[m].z, *kp::representable(rec.at(f, m).z, kp::encoding::int32_centi_mm));
    }
  }
}

}  // namespace

TEST(UsbUmockdev, RunsUnderTheWrapper) {
  const char* preload = std::getenv("LD_PRELOAD");
  ASSERT_NE(preload, nullptr) << "run under umockdev-wrapper";
  EXPECT_NE(std::string(preload).find("umockdev-preload"), std::string::npos) << preload;
}

TEST(UsbUmockdev, NoDeviceNamesTheVidPidItLookedFor) {
  ks::device_config cfg;
  cfg.link_baud = 0;
  usb_device_emulator emu(ks::device_model(recording(), cfg, {}));
  testbed bed(emu);
  kd::usb_options o;
  o.product_id = 0x9999;
  auto link = kd::make_usb_link(o);
  auto r = link->open();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.err().message.find("no USB device 1d50:9999 found"), std::string::npos) << r.err().message;
  o.product_id = 0x6188;
  o.serial = "NOPE";  // the emulated device is KS-USB-42
  auto r2 = kd::make_usb_link(o)->open();
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.err().message.find("1d50:6188 serial NOPE"), std::string::npos) << r2.err().message;
}

TEST(UsbUmockdev, MatchesTheSerialNumberString) {
  ks::device_config cfg;
  cfg.link_baud = 0;
  usb_device_emulator emu(ks::device_model(recording(), cfg, {}));
  testbed bed(emu);
  kd::usb_options o;
  o.serial = k_usb_serial;
  auto link = kd::make_usb_link(o);
  auto r = link->open();
  ASSERT_TRUE(r.ok()) << r.err().message;
  EXPECT_EQ(link->describe(), "usb 1d50:6188 serial KS-USB-42");
  link->close();
}

TEST(UsbUmockdev, FramesThroughTheBulkEndpointEqualTheRecording) {
  const auto rec = recording();
  ks::device_config cfg;
  cfg.link_baud = 0;
  cfg.loop = false;
  usb_device_emulator emu(ks::device_model(rec, cfg, {}));
  testbed bed(emu);
  kd::usb_options o;
  o.transfer_size = 1000;  // not a multiple of the 262-byte frame: packets span transfers
  o.transfers_in_flight = 4;
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_usb_link(o), fast_options());
  src.start(sink);
  const bool got = sink.wait_for([&] { return sink.frames.size() == rec.frames; });
  src.stop();
  std::lock_guard lock(sink.mutex());
  ASSERT_TRUE(got) << sink.frames.size() << " frames; events: " << sink.events.size()
                   << (sink.events.empty() ? "" : " first: " + sink.events.front().message);
  expect_frames_equal_recording(sink, rec);
  for (std::size_t i = 0; i < rec.frames; ++i) EXPECT_EQ(sink.frames[i].counter, i);
  EXPECT_TRUE(sink.dropped_counters().empty());
  EXPECT_EQ(sink.count(kd::source_event_kind::connected), 1u);
  EXPECT_NE(sink.events.front().message.find("on usb 1d50:6188"), std::string::npos) << sink.events.front().message;
  EXPECT_GT(emu.in_urbs_completed(), rec.frames * 262 / 1000);
  EXPECT_GT(emu.out_bytes(), 0u);  // identify and start went out through bulk OUT
  EXPECT_EQ(emu.detach_claims(), 1u);  // claimed with kernel-driver auto-detach
  EXPECT_EQ(emu.plain_claims(), 0u);
  EXPECT_EQ(emu.reattaches(), 1u);     // and handed back on close
}

TEST(UsbUmockdev, UnplugIsSurvivedByPolling) {
  const auto rec = recording();
  ks::device_config cfg;
  cfg.link_baud = 0;
  usb_device_emulator emu(ks::device_model(rec, cfg, {}));
  testbed bed(emu);
  kd::usb_options o;
  o.transfer_size = 777;
  o.hotplug = false;  // the fallback where libusb has no hotplug
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_usb_link(o), fast_options());
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 200; }));
  emu.unplug(50);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) >= 1; }));
  // A reopen attempt has failed (one error event per distinct problem) before the device is back.
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::error) >= 1; }));
  emu.replug();
  std::size_t before = 0;
  {
    std::lock_guard lock(sink.mutex());
    before = sink.frames.size();
  }
  const bool resumed = sink.wait_for([&] {
    return sink.count(kd::source_event_kind::connected) >= 2 && sink.frames.size() >= before + 200;
  });
  src.stop();
  std::lock_guard lock(sink.mutex());
  ASSERT_TRUE(resumed);
  expect_frames_equal_recording(sink, rec);
  const auto dropped = sink.dropped_counters();
  EXPECT_GE(dropped.size(), 50u);
  EXPECT_EQ(sink.frames.size() + dropped.size(), sink.frames.back().counter - sink.frames.front().counter + 1);
  bool claim_error = false;
  for (const auto& e : sink.events)
    claim_error |= e.kind == kd::source_event_kind::error && e.message.find("1d50:6188") != std::string::npos;
  EXPECT_TRUE(claim_error);
  EXPECT_FALSE(src.hotplug());
  EXPECT_EQ(src.stats().arrivals, 0u);
}

// Unplug → re-plug through libusb hotplug: the device leaves sysfs with a "remove" uevent and
// comes back with a new device number and an "add" uevent, which libusb's udev monitor turns into
// a LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED. The reconnect waits a minute between polls, so only the
// arrival can bring the device back within the test's limit.
TEST(UsbUmockdev, ReplugIsFoundThroughHotplug) {
  const auto rec = recording();
  ks::device_config cfg;
  cfg.link_baud = 0;
  usb_device_emulator emu(ks::device_model(rec, cfg, {}));
  testbed bed(emu);
  kd::usb_options o;
  o.transfer_size = 777;
  auto opts = fast_options();
  opts.backoff_min = opts.backoff_max = opts.hotplug_backoff_max = std::chrono::minutes(1);
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_usb_link(o), opts);
  src.start(sink);
  ASSERT_TRUE(src.hotplug()) << "libusb reports no hotplug capability";
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 200; }));
  emu.unplug(50);
  bed.remove_device();
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) >= 1; }));
  // At once: the source now waits out its minute-long backoff, and an arrival at any moment after
  // its last open() ends that wait.
  emu.replug();
  bed.plug_in(3, true);
  std::size_t before = 0;
  {
    std::lock_guard lock(sink.mutex());
    before = sink.frames.size();
  }
  const bool resumed = sink.wait_for(
      [&] { return sink.count(kd::source_event_kind::connected) >= 2 && sink.frames.size() >= before + 200; },
      std::chrono::seconds(20));
  src.stop();
  std::lock_guard lock(sink.mutex());
  if (!resumed)
    for (const auto& e : sink.events) ADD_FAILURE() << kd::event_name(e.kind) << ": " << e.message;
  ASSERT_TRUE(resumed);
  expect_frames_equal_recording(sink, rec);
  const auto dropped = sink.dropped_counters();
  EXPECT_GE(dropped.size(), 50u);
  EXPECT_EQ(sink.frames.size() + dropped.size(), sink.frames.back().counter - sink.frames.front().counter + 1);
  EXPECT_GE(src.stats().arrivals, 1u);
}
