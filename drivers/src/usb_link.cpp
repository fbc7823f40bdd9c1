#include "knotstream/drivers/usb_link.hpp"

#include <libusb.h>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace knotstream::drivers {

std::string describe_match(const usb_options& o) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04x:%04x", o.vendor_id, o.product_id);
  return o.serial.empty() ? std::string(buf) : std::string(buf) + " serial " + o.serial;
}

namespace {

class usb_link final : public byte_link {
 public:
  explicit usb_link(usb_options o) : o_(std::move(o)) {
    if (const int r = libusb_init(&ctx_); r != 0)
      throw std::runtime_error(std::string("libusb_init failed: ") + libusb_strerror(r));
  }
  ~usb_link() override {
    close();
    // No handle_events any more, hence no callback in flight: deregistering is then final.
    stop_events();
    if (hotplug_registered_) libusb_hotplug_deregister_callback(ctx_, hotplug_handle_);
    libusb_exit(ctx_);
  }

  bool watch_arrivals(std::function<void()> on_arrival) override {
    const bool want = static_cast<bool>(on_arrival);
    {
      std::lock_guard lock(arrival_mutex_);
      on_arrival_ = std::move(on_arrival);
    }
    if (!want || hotplug_registered_) return hotplug_registered_;
    if (!o_.hotplug || libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) return false;
    // Arrivals of the configured VID:PID only. The serial number cannot be matched here: reading
    // it is a control transfer, blocking work the callback must not do; open() checks it.
    const int r = libusb_hotplug_register_callback(ctx_, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, LIBUSB_HOTPLUG_NO_FLAGS,
                                                   o_.vendor_id, o_.product_id, LIBUSB_HOTPLUG_MATCH_ANY,
                                                   &usb_link::on_hotplug, this, &hotplug_handle_);
    if (r != LIBUSB_SUCCESS) return false;  // then the owner polls
    hotplug_registered_ = true;
    start_events();  // hotplug callbacks run inside libusb_handle_events: keep it running while closed
    return true;
  }

  result<void> open() override {
    close();
    libusb_device** list = nullptr;
    const ssize_t count = libusb_get_device_list(ctx_, &list);
    if (count < 0) return make_error(std::string("cannot list USB devices: ") + libusb_strerror(int(count)));
    std::string last_problem;
    for (ssize_t i = 0; i < count && handle_ == nullptr; ++i) {
      libusb_device_descriptor d{};
      if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
      if (d.idVendor != o_.vendor_id || d.idProduct != o_.product_id) continue;
      libusb_device_handle* h = nullptr;
      const int r = libusb_open(list[i], &h);
      if (r == LIBUSB_ERROR_ACCESS) {
        char where[64];
        std::snprintf(where, sizeof where, "bus %03u device %03u", libusb_get_bus_number(list[i]),
                      libusb_get_device_address(list[i]));
        last_problem = "permission denied opening USB device " + describe_match(o_) + " (" + where +
                       "): install the udev rule of docs/device.md §5 (70-knotstream.rules), reload udev and "
                       "re-plug the device";
        continue;
      }
      if (r != 0) {
        last_problem = "cannot open USB device " + describe_match(o_) + ": " + libusb_strerror(r);
        continue;
      }
      if (!o_.serial.empty()) {
        unsigned char s[256] = {};
        const int n = d.iSerialNumber ? libusb_get_string_descriptor_ascii(h, d.iSerialNumber, s, sizeof s) : -1;
        if (n < 0 || o_.serial != std::string(reinterpret_cast<char*>(s), static_cast<std::size_t>(n))) {
          libusb_close(h);
          continue;
        }
      }
      handle_ = h;
    }
    libusb_free_device_list(list, 1);
    if (handle_ == nullptr) {
      if (!last_problem.empty()) return make_error(last_problem);
      return make_error("no USB device " + describe_match(o_) +
                        " found: is it plugged in and powered? (lsusb lists what is connected)");
    }
    if (auto r = claim(); !r) {
      libusb_close(handle_);
      handle_ = nullptr;
      return r;
    }
    gone_.store(false);
    running_.store(true);
    in_flight_ = 0;
    transfers_.clear();
    for (int i = 0; i < o_.transfers_in_flight; ++i) {
      libusb_transfer* t = libusb_alloc_transfer(0);
      if (t == nullptr) break;
      buffers_.emplace_back(static_cast<std::size_t>(o_.transfer_size));
      libusb_fill_bulk_transfer(t, handle_, ep_in_, buffers_.back().data(), o_.transfer_size, &usb_link::on_transfer,
                                this, 0);
      transfers_.push_back(t);
    }
    for (libusb_transfer* t : transfers_) {
      if (libusb_submit_transfer(t) == 0) {
        std::lock_guard lock(mutex_);
        ++in_flight_;
      }
    }
    start_events();
    return {};
  }

  void close() override {
    if (handle_ == nullptr) return;
    running_.store(false);
    for (libusb_transfer* t : transfers_) libusb_cancel_transfer(t);  // fails harmlessly when done
    {
      // The event thread keeps handling events until every transfer has called back.
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, std::chrono::seconds(2), [this] { return in_flight_ == 0; });
    }
    if (!hotplug_registered_) stop_events();
    for (libusb_transfer* t : transfers_) libusb_free_transfer(t);
    transfers_.clear();
    buffers_.clear();
    libusb_release_interface(handle_, o_.interface_number);
    libusb_close(handle_);
    handle_ = nullptr;
    std::lock_guard lock(mutex_);
    queue_.clear();
  }

  result<std::size_t> read(std::span<std::uint8_t> buffer, std::chrono::milliseconds timeout) override {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, timeout, [this] { return !queue_.empty() || gone_.load(); });
    if (!queue_.empty()) {
      const std::size_t n = std::min(buffer.size(), queue_.size());
      std::copy(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(n), buffer.begin());
      queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(n));
      return n;
    }
    if (gone_.load()) return make_error("USB device " + describe_match(o_) + " gone: " + gone_reason_);
    return std::size_t{0};
  }

  result<void> write(std::span<const std::uint8_t> bytes) override {
    if (handle_ == nullptr) return make_error("not open");
    int done = 0;
    const int r = libusb_bulk_transfer(handle_, ep_out_, const_cast<std::uint8_t*>(bytes.data()),
                                       static_cast<int>(bytes.size()), &done, 1000);
    if (r != 0) return make_error(std::string("USB write failed: ") + libusb_strerror(r));
    if (done != static_cast<int>(bytes.size())) return make_error("USB write was short");
    return {};
  }

  std::uint32_t baud() const override { return 0; }
  std::string describe() const override { return "usb " + describe_match(o_); }

 private:
  result<void> claim() {
    libusb_set_auto_detach_kernel_driver(handle_, 1);  // unsupported on some platforms: then claim may fail
    if (const int r = libusb_claim_interface(handle_, o_.interface_number); r != 0) {
      if (r == LIBUSB_ERROR_BUSY)
        return make_error("USB device " + describe_match(o_) + " interface " + std::to_string(o_.interface_number) +
                          " is claimed by another program");
      return make_error("cannot claim interface of USB device " + describe_match(o_) + ": " + libusb_strerror(r));
    }
    libusb_config_descriptor* cfg = nullptr;
    if (const int r = libusb_get_active_config_descriptor(libusb_get_device(handle_), &cfg); r != 0)
      return make_error(std::string("cannot read the USB configuration: ") + libusb_strerror(r));
    ep_in_ = ep_out_ = 0;
    for (int i = 0; i < cfg->bNumInterfaces; ++i) {
      const libusb_interface& itf = cfg->interface[i];
      if (itf.num_altsetting < 1 || itf.altsetting[0].bInterfaceNumber != o_.interface_number) continue;
      const libusb_interface_descriptor& alt = itf.altsetting[0];
      for (int e = 0; e < alt.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = alt.endpoint[e];
        if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        if (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) {
          if (ep_in_ == 0) ep_in_ = ep.bEndpointAddress;
        } else if (ep_out_ == 0) {
          ep_out_ = ep.bEndpointAddress;
        }
      }
    }
    libusb_free_config_descriptor(cfg);
    if (ep_in_ == 0 || ep_out_ == 0) {
      libusb_release_interface(handle_, o_.interface_number);
      return make_error("USB device " + describe_match(o_) + " has no bulk IN/OUT endpoint pair on interface " +
                        std::to_string(o_.interface_number));
    }
    return {};
  }

  void start_events() {
    if (!events_.joinable()) events_ = std::thread([this] { event_loop(); });
  }
  void stop_events() {
    stop_events_.store(true);
    if (events_.joinable()) events_.join();
    stop_events_.store(false);
  }

  // Runs on the event thread, inside libusb_handle_events. Blocking work is not allowed here
  // (libusb's hotplug rules): it only passes the notice on to the owner, whose function flags it.
  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device*, libusb_hotplug_event, void* user) noexcept {
    auto* self = static_cast<usb_link*>(user);
    try {
      std::lock_guard lock(self->arrival_mutex_);
      if (self->on_arrival_) self->on_arrival_();
    } catch (...) {
      // No exception crosses into libusb; a lost notice is covered by the polling between them.
    }
    return 0;  // stay registered
  }

  void event_loop() {
    while (!stop_events_.load()) {
      timeval tv{0, 50'000};
      libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
    }
  }

  void mark_gone(const char* why) {
    std::lock_guard lock(mutex_);
    if (!gone_.load()) gone_reason_ = why;
    gone_.store(true);
  }

  // Runs on the event thread. No exception may leave it (libusb is C): everything it calls is
  // noexcept, or caught.
  static void LIBUSB_CALL on_transfer(libusb_transfer* t) noexcept {
    auto* self = static_cast<usb_link*>(t->user_data);
    try {
      self->completed(t);
    } catch (...) {
      self->mark_gone("internal error in the transfer callback");
      self->finished_one();
    }
  }

  void finished_one() {
    std::lock_guard lock(mutex_);
    --in_flight_;
    cv_.notify_all();
  }

  void completed(libusb_transfer* t) {
    switch (t->status) {
      case LIBUSB_TRANSFER_COMPLETED:
        if (t->actual_length > 0) {
          std::lock_guard lock(mutex_);
          queue_.insert(queue_.end(), t->buffer, t->buffer + t->actual_length);
          cv_.notify_all();
        }
        break;
      case LIBUSB_TRANSFER_TIMED_OUT:
        break;
      case LIBUSB_TRANSFER_CANCELLED:
        finished_one();
        return;
      case LIBUSB_TRANSFER_NO_DEVICE:
        mark_gone("unplugged");
        finished_one();
        return;
      case LIBUSB_TRANSFER_STALL:
        mark_gone("endpoint stalled");
        finished_one();
        return;
      default:
        mark_gone("transfer error");
        finished_one();
        return;
    }
    if (!running_.load() || libusb_submit_transfer(t) != 0) {
      if (running_.load()) mark_gone("unplugged (resubmit failed)");
      finished_one();
    }
  }

  usb_options o_;
  libusb_context* ctx_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  std::uint8_t ep_in_ = 0, ep_out_ = 0;
  std::vector<libusb_transfer*> transfers_;
  std::deque<std::vector<std::uint8_t>> buffers_;
  std::thread events_;
  std::atomic<bool> running_{false}, stop_events_{false}, gone_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
  int in_flight_ = 0;
  std::deque<std::uint8_t> queue_;
  std::string gone_reason_;
  // Hotplug: the registration (owned by the owner's thread) and the function it calls.
  bool hotplug_registered_ = false;
  libusb_hotplug_callback_handle hotplug_handle_{};
  std::mutex arrival_mutex_;
  std::function<void()> on_arrival_;
};

}  // namespace

std::unique_ptr<byte_link> make_usb_link(usb_options options) { return std::make_unique<usb_link>(std::move(options)); }

}  // namespace knotstream::drivers
