// device_source above a scripted fake link: everything above libusb — reassembly across
// transfer boundaries, short transfers, timeouts, unplug in the middle of a frame, failed opens,
// reconnect — with the emulator's device model on the other end.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <thread>
#include <mutex>

#include "knotstream/drivers/device_source.hpp"
#include "knotstream/packets/link_budget.hpp"
#include "knotstream/sim/device_model.hpp"
#include "knotstream/test/wait.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
namespace kp = knotstream::packets;
namespace ks = knotstream::sim;

namespace {

/// What the test scripts, and what the fake saw. Shared between the test and the link.
struct fake_device {
  explicit fake_device(ks::device_model m) : model(std::move(m)) {}
  std::mutex mutex;
  ks::device_model model;
  // Script.
  std::vector<std::size_t> transfer_sizes{512};  ///< cycled: the bytes one read returns at most
  int timeout_every = 0;                          ///< every Nth read is a timeout (0: never)
  int failing_opens = 0;                          ///< opens that fail before one succeeds
  std::uint32_t baud = 0;                         ///< 0: USB
  std::vector<std::uint64_t> unplug_at_bytes;     ///< unplug once this many bytes were delivered
  std::size_t frames_lost_per_unplug = 30;        ///< device frames that pass while unplugged
  // Observed.
  std::uint64_t delivered = 0;
  int opens = 0, reads = 0;
  int failing_opens_after_unplug = 0;             ///< the device re-enumerates slowly
  bool mute = false;                              ///< ignores commands (not a device of ours)
  std::vector<std::uint8_t> pending;
  bool plugged = false;
  // The device finder: hotplug notices, and whether the device is there to be opened at all.
  bool hotplug = false;                           ///< the link offers arrival notices
  bool absent_after_unplug = false;               ///< an unplug takes the device away until arrive()
  bool absent = false;
  std::function<void()> on_arrival;               ///< what the source registered (empty: none)
  int opens_while_absent = 0;

  /// The device is plugged back in: it can be opened, and (with hotplug) the notice goes out
  /// from this thread, as libusb's event thread would send it.
  void arrive(bool notify) {
    std::function<void()> f;
    {
      std::lock_guard lock(mutex);
      absent = false;
      if (notify) f = on_arrival;
    }
    if (f) f();
  }
};

class fake_link final : public kd::byte_link {
 public:
  explicit fake_link(std::shared_ptr<fake_device> d) : d_(std::move(d)) {}
  knotstream::result<void> open() override {
    std::lock_guard lock(d_->mutex);
    ++d_->opens;
    if (d_->absent) {
      ++d_->opens_while_absent;
      return knotstream::make_error("no USB device 1d50:6188 found: is it plugged in and powered?");
    }
    if (d_->failing_opens > 0) {
      --d_->failing_opens;
      return knotstream::make_error("no USB device 1d50:6188 found: is it plugged in and powered?");
    }
    d_->plugged = true;
    return {};
  }
  void close() override {
    std::lock_guard lock(d_->mutex);
    d_->plugged = false;
  }
  knotstream::result<std::size_t> read(std::span<std::uint8_t> buf, std::chrono::milliseconds) override {
    std::lock_guard lock(d_->mutex);
    if (!d_->plugged) return knotstream::make_error("unplugged");
    ++d_->reads;
    if (d_->timeout_every > 0 && d_->reads % d_->timeout_every == 0) return std::size_t{0};
    while (d_->model.streaming() && d_->pending.size() < 4096) d_->model.emit_next(d_->pending);
    const std::size_t size = d_->transfer_sizes[static_cast<std::size_t>(d_->reads) % d_->transfer_sizes.size()];
    std::size_t n = std::min({size, buf.size(), d_->pending.size()});
    if (!d_->unplug_at_bytes.empty() && d_->delivered + n >= d_->unplug_at_bytes.front()) {
      // Deliver up to the unplug point (mid-frame), then the device is gone.
      n = static_cast<std::size_t>(d_->unplug_at_bytes.front() - d_->delivered);
      d_->unplug_at_bytes.erase(d_->unplug_at_bytes.begin());
      std::copy_n(d_->pending.begin(), n, buf.begin());
      d_->delivered += n;
      unplug();
      if (n > 0) return n;
      return knotstream::make_error("unplugged");  // an unplug right at a read boundary
    }
    std::copy_n(d_->pending.begin(), n, buf.begin());
    d_->pending.erase(d_->pending.begin(), d_->pending.begin() + static_cast<std::ptrdiff_t>(n));
    d_->delivered += n;
    return n;
  }
  knotstream::result<void> write(std::span<const std::uint8_t> bytes) override {
    std::lock_guard lock(d_->mutex);
    if (!d_->plugged) return knotstream::make_error("not open");
    if (!d_->mute) d_->model.receive(bytes, 0, d_->pending);
    return {};
  }
  std::uint32_t baud() const override { return d_->baud; }
  std::string describe() const override { return "fake usb"; }
  bool watch_arrivals(std::function<void()> on_arrival) override {
    std::lock_guard lock(d_->mutex);
    if (!d_->hotplug) return false;
    d_->on_arrival = std::move(on_arrival);
    return true;
  }

 private:
  // Called with the lock held. The partial frame in flight and the frames that pass while
  // unplugged never reach the host; the device keeps counting.
  void unplug() {
    d_->plugged = false;
    d_->pending.clear();
    d_->failing_opens = d_->failing_opens_after_unplug;
    d_->absent = d_->absent_after_unplug;
    for (std::size_t i = 0; i < d_->frames_lost_per_unplug && d_->model.streaming(); ++i) {
      std::vector<std::uint8_t> void_bytes;
      d_->model.emit_next(void_bytes);
    }
  }
  std::shared_ptr<fake_device> d_;
};

}  // namespace

namespace {

std::shared_ptr<fake_device> make_device(const knotstream::trajectory& rec, ks::device_config cfg = {}) {
  cfg.link_baud = 0;
  return std::make_shared<fake_device>(ks::device_model(rec, cfg, {}));
}

/// Every received frame equals the recording at the spec's resolution; the counters have no
/// unexplained hole: received + reported dropped = span.
void expect_consistent(const knotstream::test::recording_sink& sink, const knotstream::trajectory& rec,
                       kp::encoding e = kp::encoding::int32_centi_mm) {
  ASSERT_FALSE(sink.frames.empty());
  for (std::size_t i = 0; i < sink.frames.size(); ++i) {
    const auto& fr = sink.frames[i];
    if (i > 0) {
      ASSERT_GT(fr.counter, sink.frames[i - 1].counter);
    }
    const std::size_t f = static_cast<std::size_t>(fr.counter % rec.frames);
    ASSERT_EQ(fr.marker_count(), rec.marker_count());
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      ASSERT_EQ(fr.valid(m), rec.is_valid(f, m)) << fr.counter << ' ' << m;
      if (!rec.is_valid(f, m)) continue;
      ASSERT_EQ(fr.positions_mm[m].x, *kp::representable(rec.at(f, m).x, e));
      ASSERT_EQ(fr.positions_mm[m].y, *kp::representable(rec.at(f, m).y, e));
      ASSERT_EQ(fr.positions_mm[m].z, *kp::representable(rec.at(f, m).z, e));
    }
  }
  const auto dropped = sink.dropped_counters();
  EXPECT_EQ(sink.frames.size() + dropped.size(), sink.frames.back().counter - sink.frames.front().counter + 1);
}

kd::device_options fast_options() {
  kd::device_options o;
  o.reply_timeout = std::chrono::milliseconds(300);
  o.backoff_min = std::chrono::milliseconds(5);
  o.backoff_max = std::chrono::milliseconds(40);
  o.read_timeout = std::chrono::milliseconds(10);
  return o;
}

}  // namespace

TEST(FakeUsb, ReassemblesFramesAcrossTransferBoundariesShortTransfersAndTimeouts) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->transfer_sizes = {1, 7, 512, 3, 100, 64, 2048, 261, 263};
  dev->timeout_every = 5;
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), fast_options());
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 2 * rec.frames; }));
  src.stop();
  std::lock_guard lock(sink.mutex());
  expect_consistent(sink, rec);
  EXPECT_EQ(sink.frames.front().counter, 0u);
  EXPECT_TRUE(sink.dropped_counters().empty());
  ASSERT_EQ(sink.count(kd::source_event_kind::connected), 1u);
  EXPECT_NE(sink.events.front().message.find("18 markers at 240 Hz"), std::string::npos) << sink.events.front().message;
  const auto st = src.stats();
  EXPECT_EQ(st.stream.packets.bytes_skipped, 0u);
  EXPECT_EQ(st.stream.frames, st.frames);
  ASSERT_TRUE(src.identity().has_value());
  EXPECT_EQ(src.identity()->labels, rec.labels);
}

TEST(FakeUsb, UnplugMidFrameIsSurvivedAndTheGapIsReported) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->transfer_sizes = {333};
  // None on a frame boundary (262-byte frames); the third lands in the handshake of the reconnect.
  dev->unplug_at_bytes = {5000, 40'000, 41'000};
  dev->failing_opens_after_unplug = 3;
  dev->frames_lost_per_unplug = 30;
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), fast_options());
  src.start(sink);
  const bool done = sink.wait_for([&] {
    return sink.count(kd::source_event_kind::connected) == 3 && sink.frames.size() > 300;
  });
  if (!done) {
    std::lock_guard lock(sink.mutex());
    for (const auto& e : sink.events) ADD_FAILURE() << kd::event_name(e.kind) << ": " << e.message;
  }
  ASSERT_TRUE(done);
  src.stop();
  std::lock_guard lock(sink.mutex());
  expect_consistent(sink, rec);
  EXPECT_EQ(sink.count(kd::source_event_kind::disconnected), 2u);
  // Failed reopens are reported once per reconnect, with the message the user needs; the unplug
  // during a handshake is an error of that handshake.
  std::size_t no_device = 0, in_handshake = 0;
  for (const auto& e : sink.events) {
    if (e.kind != kd::source_event_kind::error) continue;
    no_device += e.message.find("no USB device 1d50:6188") != std::string::npos;
    in_handshake += e.message == "unplugged";
  }
  EXPECT_EQ(no_device, 3u);
  EXPECT_EQ(in_handshake, 1u);
  // Each unplug: the frame cut in half, the frames in the fake's buffer, and the 30 that passed.
  std::size_t ranges = 0;
  for (const auto& e : sink.events) {
    if (e.kind != kd::source_event_kind::dropped) continue;
    ++ranges;
    EXPECT_GE(e.count, 31u);
  }
  EXPECT_EQ(ranges, 3u);
  const auto st = src.stats();
  EXPECT_GT(st.stream.packets.bytes_discarded, 0u);  // the halves of the cut frames
  EXPECT_EQ(st.stream.packets.bytes_skipped, 0u);
  EXPECT_EQ(st.stream.packets.crc_failures, 0u);
  EXPECT_EQ(st.connects, 3u);
}

TEST(FakeUsb, SetsTheRequestedRate) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  auto opts = fast_options();
  opts.rate_hz = 1000;
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), opts);
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 10; }));
  src.stop();
  EXPECT_EQ(src.identity()->rate_hz, 1000);
  std::lock_guard lock(dev->mutex);
  EXPECT_EQ(dev->model.rate_hz(), 1000);
}

TEST(FakeSerial, RefusesAConfigurationTheLinkCannotCarry) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->baud = 115'200;  // 18 markers at 240 Hz need 629 kbaud
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), fast_options());
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::error) == 1; }));
  src.stop();
  EXPECT_TRUE(src.failed());
  EXPECT_EQ(sink.count(kd::source_event_kind::connected), 0u);
  const std::string& msg = sink.events.front().message;
  EXPECT_NE(msg.find("115200 baud"), std::string::npos) << msg;
  EXPECT_NE(msg.find("USB"), std::string::npos) << msg;
  EXPECT_TRUE(sink.frames.empty());
}

TEST(FakeUsb, ARateTheDeviceRefusesIsAClearFatalError) {
  ks::device_config cfg;
  auto dev = make_device(knotstream::test::bundled_trajectory(), cfg);
  {
    // The device itself sits behind a slow serial line the host does not know about.
    std::lock_guard lock(dev->mutex);
    cfg.link_baud = 921'600;
    dev->model = ks::device_model(knotstream::test::bundled_trajectory(), cfg, {});
  }
  auto opts = fast_options();
  opts.rate_hz = 1000;
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), opts);
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::error) == 1; }));
  src.stop();
  EXPECT_TRUE(src.failed());
  EXPECT_NE(sink.events.front().message.find("device refused set-rate: link capacity exceeded"), std::string::npos)
      << sink.events.front().message;
}

TEST(FakeUsb, ASilentDeviceIsReportedAndRetried) {
  auto dev = make_device(knotstream::test::bundled_trajectory());
  dev->mute = true;
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), fast_options());
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::error) >= 2; }));
  src.stop();
  EXPECT_FALSE(src.failed());
  EXPECT_NE(sink.events.front().message.find("no reply to identify within 300 ms"), std::string::npos)
      << sink.events.front().message;
  std::lock_guard lock(dev->mutex);
  EXPECT_GE(dev->opens, 2);
}

TEST(FakeUsb, ADeviceThatWentSilentIsRestarted) {
  // The device restarts behind a link that stays up: it stops streaming and its counter starts
  // again from 0. The driver notices the silence, runs the handshake again and carries on with a
  // monotonic counter.
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  auto opts = fast_options();
  opts.stall_timeout = std::chrono::milliseconds(300);
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), opts);
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 100; }));
  {
    std::lock_guard lock(dev->mutex);
    ks::device_config cfg;
    cfg.link_baud = 0;
    dev->model = ks::device_model(rec, cfg, {});  // power cycle: stopped, counter 0
    dev->pending.clear();
  }
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::connected) >= 2 && sink.frames.size() >= 300; }));
  src.stop();
  std::lock_guard lock(sink.mutex());
  std::size_t silent = 0;
  for (const auto& e : sink.events)
    silent += e.kind == kd::source_event_kind::disconnected && e.message.find("no data for 300 ms") != std::string::npos;
  EXPECT_GE(silent, 1u);
  for (std::size_t i = 1; i < sink.frames.size(); ++i) ASSERT_GT(sink.frames[i].counter, sink.frames[i - 1].counter);
  EXPECT_GE(src.stats().stream.counter_resets, 1u);
}

// Reconnect by hotplug: after an unplug the source waits for the arrival notice instead of
// polling, and the notice reconnects at once. backoff_min of a minute: without the notice the
// device would not be reopened within the test's 10 s limit.
TEST(FakeUsbHotplug, AnArrivalNoticeTriggersTheReconnect) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->hotplug = true;
  dev->absent_after_unplug = true;
  dev->transfer_sizes = {333};
  dev->unplug_at_bytes = {5000};
  auto opts = fast_options();
  opts.backoff_min = opts.backoff_max = opts.hotplug_backoff_max = std::chrono::minutes(1);
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), opts);
  src.start(sink);
  EXPECT_TRUE(src.hotplug());
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) == 1; }));
  // A window in which nothing may happen (an absence cannot be waited for): 200 ms is 40 of
  // fast_options()' 5 ms polls.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  {
    std::lock_guard lock(dev->mutex);
    EXPECT_EQ(dev->opens, 1);  // no polling while the device is away
  }
  dev->arrive(true);
  const bool back = sink.wait_for([&] {
    return sink.count(kd::source_event_kind::connected) == 2 && sink.frames.size() > 100;
  });
  src.stop();
  ASSERT_TRUE(back) << "the arrival notice did not reconnect";
  std::lock_guard lock(sink.mutex());
  expect_consistent(sink, rec);
  EXPECT_GT(sink.dropped_counters().size(), 30u);  // the unplug is an explicit gap
  EXPECT_EQ(src.stats().arrivals, 1u);
  std::lock_guard dlock(dev->mutex);
  EXPECT_EQ(dev->opens, 2);
  EXPECT_FALSE(dev->on_arrival) << "stop() must withdraw the arrival function";
}

// With hotplug the polling between notices slows down to hotplug_backoff_max (a safety net), and
// an arrival restarts the backoff from backoff_min, so a device that needs a moment before it
// can be opened (udev still applying its permissions) is reopened quickly.
TEST(FakeUsbHotplug, PollsOnlySlowlyBetweenNoticesAndRetriesQuicklyAfterOne) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->hotplug = true;
  dev->absent_after_unplug = true;
  dev->transfer_sizes = {333};
  dev->unplug_at_bytes = {5000};
  auto opts = fast_options();  // backoff 5 … 40 ms without hotplug
  opts.hotplug_backoff_max = std::chrono::minutes(1);
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), opts);
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) == 1; }));
  // The behaviour under test is a rate: open attempts counted over a window of 1.5 s.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  int absent_opens = 0;
  {
    std::lock_guard lock(dev->mutex);
    absent_opens = dev->opens_while_absent;
    dev->failing_opens = 2;  // present, but the first two opens still fail
  }
  // Doubling from 5 ms: at most ~9 attempts in 1.5 s; polling capped at 40 ms would make ~37.
  EXPECT_LE(absent_opens, 12);
  EXPECT_GE(absent_opens, 1);
  dev->arrive(true);
  const bool back = sink.wait_for([&] { return sink.count(kd::source_event_kind::connected) == 2; });
  src.stop();
  ASSERT_TRUE(back);
  std::lock_guard dlock(dev->mutex);
  EXPECT_EQ(dev->failing_opens, 0);
  EXPECT_GE(src.stats().arrivals, 1u);
}

// A link without arrival notices (hotplug unsupported or switched off): the source polls open()
// with backoff and reconnects when the device is back, without any notice.
TEST(FakeUsbHotplug, WithoutHotplugTheSourceFallsBackToPolling) {
  const auto rec = knotstream::test::bundled_trajectory();
  auto dev = make_device(rec);
  dev->hotplug = false;
  dev->absent_after_unplug = true;
  dev->transfer_sizes = {333};
  dev->unplug_at_bytes = {5000};
  knotstream::test::recording_sink sink;
  kd::device_source src(std::make_unique<fake_link>(dev), fast_options());
  src.start(sink);
  EXPECT_FALSE(src.hotplug());
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) == 1; }));
  // It polls: no sink event marks a repeated failure, so look at the fake.
  ASSERT_TRUE(knotstream::test::wait_until(
      [&] {
        std::lock_guard lock(dev->mutex);
        return dev->opens_while_absent >= 3;
      },
      std::chrono::seconds(10), "three open attempts while the device is away"));
  dev->arrive(false);
  const bool back = sink.wait_for([&] {
    return sink.count(kd::source_event_kind::connected) == 2 && sink.frames.size() > 100;
  });
  src.stop();
  ASSERT_TRUE(back);
  std::lock_guard lock(sink.mutex());
  expect_consistent(sink, rec);
  EXPECT_EQ(src.stats().arrivals, 0u);
}
