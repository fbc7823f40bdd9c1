// The daemon's adapter over the drivers library's device sources (serial tty, USB bulk): their
// frame_sink events become the daemon's sink calls, with the device's identity (labels, rate)
// read from the source when it connects.
#include <cmath>
#include <stdexcept>

#include "knotstream/daemon/frame_source.hpp"
#include "knotstream/drivers/device_source.hpp"
#include "knotstream/drivers/serial_link.hpp"
#include "knotstream/drivers/usb_link.hpp"

namespace knotstream::daemon {
namespace {

class device_adapter final : public frame_source, private drivers::frame_sink {
 public:
  explicit device_adapter(std::unique_ptr<drivers::device_source> s) : source_(std::move(s)) {}
  ~device_adapter() override { stop(); }

  void start(daemon::frame_sink& sink) override {
    sink_ = &sink;
    source_->start(*this);
  }
  void stop() override { source_->stop(); }
  [[nodiscard]] std::string describe() const override { return source_->describe(); }

 private:
  void connected() {
    const auto id = source_->identity();
    if (!id) return;
    source_identity s;
    s.labels = id->labels;
    s.rate_hz = id->rate_hz;
    s.device_model = id->model + (id->firmware.empty() ? "" : " fw " + id->firmware);
    s.device_serial = id->serial;
    sink_->on_connected(s);
    announced_ = true;
  }
  void on_frame(frame&& f) override {
    if (!announced_) connected();
    if (announced_) sink_->on_frame(std::move(f));
  }
  void on_event(const drivers::source_event& e) override {
    switch (e.kind) {
      case drivers::source_event_kind::connected: connected(); break;
      case drivers::source_event_kind::disconnected: sink_->on_disconnected(e.message); break;
      case drivers::source_event_kind::dropped: sink_->on_dropped(e.first, e.first + e.count); break;
      case drivers::source_event_kind::error: sink_->on_error(e.message); break;
    }
  }

  std::unique_ptr<drivers::device_source> source_;
  daemon::frame_sink* sink_ = nullptr;
  bool announced_ = false;  // only touched on the source's thread
};

drivers::device_options device_options_of(double rate_hz) {
  drivers::device_options o;
  o.rate_hz = static_cast<std::uint16_t>(std::lround(rate_hz));
  return o;
}

}  // namespace

std::unique_ptr<frame_source> make_serial_source(const std::string& device, std::uint32_t baud, double rate_hz) {
  auto link = drivers::make_serial_link(drivers::serial_options{device, baud});
  return std::make_unique<device_adapter>(std::make_unique<drivers::device_source>(std::move(link), device_options_of(rate_hz)));
}

std::unique_ptr<frame_source> make_usb_source(std::uint16_t vid, std::uint16_t pid, const std::string& serial, double rate_hz) {
  drivers::usb_options u;
  u.vendor_id = vid;
  u.product_id = pid;
  u.serial = serial;
  auto link = drivers::make_usb_link(u);
  return std::make_unique<device_adapter>(std::make_unique<drivers::device_source>(std::move(link), device_options_of(rate_hz)));
}

}  // namespace knotstream::daemon
