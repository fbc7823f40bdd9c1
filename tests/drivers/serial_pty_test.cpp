// Integration: knotstream-sim's pty shell → serial_link → device_source. Frames equal the
// recording's at the spec's resolution; injected faults are reported exactly; an unplug of the
// tty is survived.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "knotstream/drivers/device_source.hpp"
#include "knotstream/drivers/serial_link.hpp"
#include "knotstream/packets/link_budget.hpp"
#include "knotstream/sim/pty_server.hpp"
#include "knotstream/test/wait.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
namespace kp = knotstream::packets;
namespace ks = knotstream::sim;
using knotstream::marker_status;

namespace {

/// The emulator on its own thread; always stopped and joined, even when a test fails.
class sim_fixture {
 public:
  sim_fixture(knotstream::trajectory rec, ks::device_config cfg, ks::fault_config faults)
      : dir_(std::filesystem::temp_directory_path() / ("knotstream-sim-test-" + std::to_string(::getpid()) + "-" +
                                                       std::to_string(next_id_++))),
        model_(std::move(rec), cfg, faults) {
    std::filesystem::create_directories(dir_);
    server_ = std::make_unique<ks::pty_server>(model_, ks::pty_options{dir_ / "tty", {}});
    thread_ = std::thread([this] { server_->run(); });
  }
  ~sim_fixture() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void stop() {
    if (server_) server_->stop();
    if (thread_.joinable()) thread_.join();
  }
  std::string path() const { return (dir_ / "tty").string(); }
  /// Only after stop().
  const ks::device_model& model() const { return model_; }

 private:
  static inline int next_id_ = 0;
  std::filesystem::path dir_;
  ks::device_model model_;
  std::unique_ptr<ks::pty_server> server_;
  std::thread thread_;
};

kd::device_options options(std::uint16_t rate) {
  kd::device_options o;
  o.rate_hz = rate;
  o.backoff_min = std::chrono::milliseconds(20);
  o.backoff_max = std::chrono::milliseconds(200);
  o.read_timeout = std::chrono::milliseconds(20);
  return o;
}

/// Every frame bit-exact against the recording (with the emulator's occlusion bursts applied).
void expect_frames_match(const knotstream::test::recording_sink& sink, const knotstream::trajectory& rec,
                         kp::encoding e, std::uint64_t counter_start,
                         const std::map<std::uint64_t, std::set<std::uint16_t>>& hidden = {},
                         const std::map<std::uint64_t, std::uint16_t>& flagged = {}) {
  ASSERT_FALSE(sink.frames.empty());
  for (const auto& fr : sink.frames) {
    const auto f = static_cast<std::size_t>((fr.counter - counter_start) % rec.frames);
    ASSERT_EQ(fr.marker_count(), rec.marker_count());
    const auto h = hidden.find(fr.counter);
    const auto q = flagged.find(fr.counter);
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      const bool occ = h != hidden.end() && h->second.count(static_cast<std::uint16_t>(m));
      const bool visible = rec.is_valid(f, m) && !occ;
      const bool low = q != flagged.end() && q->second == m;
      ASSERT_EQ(fr.status[m], !visible ? marker_status::occluded
                              : low    ? marker_status::low_quality
                                       : marker_status::visible)
          << "counter " << fr.counter << " marker " << m;
      if (!visible) continue;
      ASSERT_EQ(fr.positions_mm[m].x, *kp::representable(rec.at(f, m).x, e));
      ASSERT_EQ(fr.positions_mm[m].y, *kp::representable(rec.at(f, m).y, e));
      ASSERT_EQ(fr.positions_mm[m].z, *kp::representable(rec.at(f, m).z, e));
    }
    EXPECT_GT(fr.host_time_ns, 0);
  }
}

}  // namespace

TEST(SerialPty, At100HzTheFramesEqualTheRecording) {
  const auto rec = knotstream::test::bundled_trajectory();
  ks::device_config cfg;
  cfg.link_baud = 921'600;
  sim_fixture sim(rec, cfg, {});
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 921'600}), options(100));
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 150; }, std::chrono::seconds(8)));
  src.stop();
  sim.stop();
  std::lock_guard lock(sink.mutex());
  expect_frames_match(sink, rec, cfg.frame_encoding, 0);
  for (std::size_t i = 0; i < sink.frames.size(); ++i) EXPECT_EQ(sink.frames[i].counter, i);
  // 100 Hz: the device clock advances 10 ms per frame.
  EXPECT_EQ(sink.frames[100].device_time_us - sink.frames[0].device_time_us, 1'000'000u);
  EXPECT_EQ(sink.count(kd::source_event_kind::connected), 1u);
  EXPECT_EQ(sink.count(kd::source_event_kind::dropped), 0u);
  const auto st = src.stats();
  EXPECT_EQ(st.stream.packets.bytes_skipped, 0u);
  EXPECT_EQ(st.stream.packets.crc_failures, 0u);
  EXPECT_EQ(sim.model().rate_hz(), 100);
}

TEST(SerialPty, At1000HzWith104MarkersOver12Mbaud) {
  // 104 markers in int24 at 1000 Hz need 10.68 Mbaud of the 10.8 usable at 12 Mbaud.
  const auto rec = knotstream::test::tiled(knotstream::test::bundled_trajectory(), 104);
  ASSERT_EQ(rec.marker_count(), 104u);
  ks::device_config cfg;
  cfg.link_baud = 12'000'000;
  cfg.frame_encoding = kp::encoding::int24_centi_mm;
  sim_fixture sim(rec, cfg, {});
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 12'000'000}), options(1000));
  src.start(sink);
  const bool got = sink.wait_for([&] { return sink.frames.size() >= 2000; }, std::chrono::seconds(10));
  src.stop();
  sim.stop();
  std::lock_guard lock(sink.mutex());
  ASSERT_TRUE(got) << sink.frames.size() << " frames; first event: "
                   << (sink.events.empty() ? "none" : sink.events.front().message);
  expect_frames_match(sink, rec, cfg.frame_encoding, 0);
  EXPECT_EQ(sink.frames.back().counter + 1, sink.frames.size());  // none lost
  EXPECT_EQ(sink.frames[1000].device_time_us - sink.frames[0].device_time_us, 1'000'000u);
  EXPECT_EQ(src.stats().stream.packets.bytes_skipped, 0u);
}

TEST(SerialPty, TheDriverRefusesWhatTheLineCannotCarry) {
  // The same 104 markers in int32 need 13.8 Mbaud at 1000 Hz.
  const auto rec = knotstream::test::tiled(knotstream::test::bundled_trajectory(), 104);
  ks::device_config cfg;
  cfg.link_baud = 12'000'000;
  sim_fixture sim(rec, cfg, {});
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 12'000'000}), options(1000));
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::error) >= 1; }));
  src.stop();
  sim.stop();
  EXPECT_TRUE(src.failed());
  std::lock_guard lock(sink.mutex());
  EXPECT_NE(sink.events.front().message.find("needs 13800000 baud"), std::string::npos) << sink.events.front().message;
  EXPECT_TRUE(sink.frames.empty());
}

TEST(SerialPty, InjectedFaultsAreReportedExactly) {
  const auto rec = knotstream::test::bundled_trajectory();
  ks::device_config cfg;
  cfg.link_baud = 3'000'000;
  cfg.loop = false;                  // the stream ends, so every injected byte gets read
  cfg.counter_start = 0xFFFF'FE00u;  // and the counter wraps on the way
  ks::fault_config faults;
  faults.seed = 4242;
  faults.garbage = 0.03;
  faults.bitflip = 0.03;
  faults.drop = 0.03;
  faults.occlusion = 0.01;
  faults.occlusion_frames = 12;
  faults.low_quality = 0.02;
  faults.stall = 0.004;
  faults.stall_ms = 60;
  faults.fault_before = rec.frames - 5;  // the last frames are clean: every loss is revealed
  sim_fixture sim(rec, cfg, faults);
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 3'000'000}), options(1000));
  src.start(sink);
  const std::uint64_t last = cfg.counter_start + rec.frames - 1;
  const bool got = sink.wait_for([&] { return !sink.frames.empty() && sink.frames.back().counter == last; });
  src.stop();
  sim.stop();
  ASSERT_TRUE(got);
  const auto& model = sim.model();
  const auto& c = model.counters();
  ASSERT_GT(c.garbage_bytes, 0u);
  ASSERT_GT(c.bitflips, 5u);
  ASSERT_GT(c.drops, 5u);
  ASSERT_GT(c.occlusion_bursts, 0u);
  const auto st = src.stats();
  EXPECT_EQ(st.stream.packets.bytes_skipped, c.garbage_bytes);
  EXPECT_EQ(st.stream.packets.crc_failures, c.bitflips);
  EXPECT_EQ(st.stream.counter_wraps, 1u);
  EXPECT_EQ(st.stream.frames_dropped, c.bitflips + c.drops);
  std::lock_guard lock(sink.mutex());
  EXPECT_EQ(sink.dropped_counters(), model.missing());
  EXPECT_EQ(sink.frames.size(), rec.frames - model.missing().size());
  ASSERT_GT(c.low_quality, 0u);
  std::map<std::uint64_t, std::set<std::uint16_t>> hidden;
  std::map<std::uint64_t, std::uint16_t> flagged;
  for (const auto& f : model.faults()) {
    if (f.kind == ks::fault_kind::occlusion)
      for (std::uint64_t k = 0; k < f.detail; ++k) hidden[f.counter + k].insert(f.markers.begin(), f.markers.end());
    if (f.kind == ks::fault_kind::low_quality) flagged[f.counter] = f.markers.at(0);
  }
  expect_frames_match(sink, rec, cfg.frame_encoding, cfg.counter_start, hidden, flagged);
}

TEST(SerialPty, AnUnplugOfTheTtyIsSurvived) {
  const auto rec = knotstream::test::bundled_trajectory();
  ks::device_config cfg;
  cfg.link_baud = 921'600;
  ks::fault_config faults;
  faults.disconnect_every_s = 0.4;
  faults.disconnect_ms = 250;
  sim_fixture sim(rec, cfg, faults);
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 921'600}), options(200));
  src.start(sink);
  const bool got = sink.wait_for([&] {
    return sink.count(kd::source_event_kind::connected) >= 3 && sink.frames.size() > 0 &&
           sink.frames.back().counter > 350;
  });
  src.stop();
  sim.stop();
  std::lock_guard lock(sink.mutex());
  ASSERT_TRUE(got) << sink.events.size() << " events";
  EXPECT_GE(sink.count(kd::source_event_kind::disconnected), 2u);
  expect_frames_match(sink, rec, cfg.frame_encoding, 0);
  // No frame unaccounted for: received + reported dropped covers the whole span, and every frame
  // the emulator lost while unplugged is in a reported range.
  const auto dropped = sink.dropped_counters();
  EXPECT_EQ(sink.frames.size() + dropped.size(), sink.frames.back().counter - sink.frames.front().counter + 1);
  const std::set<std::uint64_t> reported(dropped.begin(), dropped.end());
  std::size_t lost_checked = 0;
  for (std::uint64_t m : sim.model().missing()) {
    if (m > sink.frames.back().counter) continue;
    EXPECT_EQ(reported.count(m), 1u) << m;
    ++lost_checked;
  }
  EXPECT_GE(lost_checked, 2u * 40u);  // ≥ 250 ms at 200 Hz per unplug
  // The emulator's counters say what the host really got (issue #18, item 21c): a frame still in
  // the tty when it was pulled (or when the emulator stopped, after the driver) is not sent but
  // undelivered, and is among the missing frames; so within the span the host received, the
  // frames it was told are lost are exactly the emulator's missing ones.
  const auto& c = sim.model().counters();
  EXPECT_EQ(sink.frames.size(), c.frames_sent);
  EXPECT_EQ(c.frames_sent + c.frames_undelivered + c.frames_lost_unplugged, c.frames_generated);
  std::set<std::uint64_t> missing_in_span;
  for (std::uint64_t m : sim.model().missing())
    if (m >= sink.frames.front().counter && m <= sink.frames.back().counter) missing_in_span.insert(m);
  EXPECT_EQ(reported, missing_in_span);
  // While unplugged the tty path is gone: the driver said so.
  bool said_missing = false;
  for (const auto& e : sink.events)
    said_missing |= e.kind == kd::source_event_kind::error && e.message.find("no serial device at") != std::string::npos;
  EXPECT_TRUE(said_missing);
}

// Nobody reads the tty: the emulator streams (autostart) and is unplugged twice, and none of its
// frames counts as sent; each is undelivered (in the tty when it was pulled or at the stop) or
// lost unplugged, and each is missing. (It used to count every frame written to the pty as sent.)
TEST(SerialPty, FramesTheHostNeverReadAreNotCountedAsSent) {
  const auto rec = knotstream::test::bundled_trajectory();
  ks::device_config cfg;
  cfg.autostart = true;
  ks::fault_config faults;
  faults.fault_after = 0;
  faults.disconnect_every_s = 0.1;
  faults.disconnect_ms = 100;
  sim_fixture sim(rec, cfg, faults);
  // The link is gone while the tty is unplugged: wait until it came back twice.
  bool present = true;
  int returns = 0;
  ASSERT_TRUE(knotstream::test::wait_until(
      [&] {
        const bool now = std::filesystem::is_symlink(sim.path());
        returns += now && !present;
        present = now;
        return returns >= 2;
      },
      std::chrono::seconds(10), "two unplugs of the tty", std::chrono::milliseconds(2)));
  sim.stop();
  const auto& c = sim.model().counters();
  EXPECT_GE(c.disconnects, 2u);
  EXPECT_EQ(c.frames_sent, 0u) << c.frames_undelivered << " undelivered";
  EXPECT_GT(c.frames_undelivered, 0u);
  EXPECT_EQ(c.frames_undelivered + c.frames_lost_unplugged, c.frames_generated);
  EXPECT_EQ(sim.model().missing().size(), c.frames_generated);
  std::size_t logged = 0;
  for (const auto& f : sim.model().faults()) logged += f.kind == ks::fault_kind::undelivered;
  EXPECT_EQ(logged, c.frames_undelivered);
}

// knotstream-sim --no-loop (issue #18, item 16): once the recording's last frame is out, the
// device streams nothing more. The driver restarts a silent stream (stall_timeout), and each
// restart's start is refused ("the recording ended"), so the host never sees a frame past the
// recording's last one (it used to get the recording's frame 0 once more per restart).
TEST(SerialPty, AnEndedRecordingSendsNothingMoreWhateverTheDriverRestarts) {
  auto rec = knotstream::test::bundled_trajectory();
  const std::size_t n = 60;  // a quarter second at 240 Hz
  ASSERT_GT(rec.frames, n);
  rec.frames = n;
  rec.positions_mm.resize(n * rec.marker_count());
  rec.valid.resize(n * rec.marker_count());
  ks::device_config cfg;
  cfg.link_baud = 921'600;
  cfg.loop = false;
  sim_fixture sim(rec, cfg, {});
  auto opts = options(240);
  opts.stall_timeout = std::chrono::milliseconds(150);  // restart soon after the end
  knotstream::test::recording_sink sink;
  kd::device_source src(kd::make_serial_link({sim.path(), 921'600}), opts);
  src.start(sink);
  auto refusals = [&] {
    std::size_t k = 0;
    for (const auto& e : sink.events)
      k += e.kind == kd::source_event_kind::error && e.message.find("the recording ended") != std::string::npos;
    return k;
  };
  // Two refused restarts after the end, or (the fault) frames past the recording's end.
  const bool settled = sink.wait_for([&] { return refusals() >= 2 || sink.frames.size() > n + 1; },
                                     std::chrono::seconds(20));
  src.stop();
  sim.stop();
  ASSERT_TRUE(settled) << "the driver neither restarted twice nor got more frames";
  std::lock_guard lock(sink.mutex());
  ASSERT_EQ(sink.frames.size(), n) << "frames after the end of a --no-loop recording";
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(sink.frames[i].counter, i);
  expect_frames_match(sink, rec, cfg.frame_encoding, 0);
  EXPECT_GE(refusals(), 2u);
  for (const auto& e : sink.events) {
    if (e.kind != kd::source_event_kind::error) continue;
    EXPECT_NE(e.message.find("device refused start: not ready: the recording ended after 60 frames"),
              std::string::npos)
        << e.message;
  }
  EXPECT_TRUE(sim.model().ended());
  EXPECT_EQ(sim.model().counters().frames_sent, n);
  EXPECT_EQ(sink.count(kd::source_event_kind::connected), 1u);
}
