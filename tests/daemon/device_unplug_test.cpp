// Device unplug and replug through the emulator: knotstream-sim on a pty streams the bundled
// recording once (--no-loop), knotstreamd reads it with its serial source, a recorder (the test
// client) receives the session. The emulator pulls its tty twice mid-session. The daemon must keep
// its one session, say so in the stream (DEVICE_EVENT disconnected / connected, DROP ranges), count
// exactly the frames that never arrived, and every delivered sample must be within the bound of
// what the device sent. The driver's counters (CRC errors of the bit flips injected as well) must
// reach STATS.
//
// Bounded: ctest TIMEOUT and a watchdog inside. Nothing here times anything: the emulator's faults
// are placed by frame counter (seeded), and the test waits for counts, not for durations.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <future>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/daemon_process.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/test_client.hpp"
#include "knotstream/test/wait.hpp"

namespace knotstream {
namespace {

using namespace std::chrono_literals;

constexpr double k_bound_mm = 1.0;

using test::eventually;
using test::read_text;

// One STATS record from the daemon, as name -> value (empty when none came).
std::map<std::string, double> query_stats(std::uint16_t port, protocol::session_id* session = nullptr) {
  std::map<std::string, double> out;
  test::test_client c(port);
  const auto w = c.handshake(protocol::role::viewer, {}, "unplug-test-stats");
  if (session != nullptr) *session = w.session;
  c.send(protocol::stats_request{});
  for (int i = 0; i < 20; ++i) {
    auto r = c.next();
    if (!r) break;
    if (const auto* s = std::get_if<protocol::stats>(&r->body)) {
      for (const auto& e : s->entries) out[e.name] = e.value;
      break;
    }
  }
  return out;
}

// The emulator's fault log (knotstream-sim --fault-log): "<kind> <counter> <detail>" lines.
struct fault_log {
  std::vector<std::uint64_t> unplugs;  // counter of the first frame each unplug swallowed
  std::set<std::uint64_t> bitflips;    // frames sent with a corrupt CRC
  std::set<std::uint64_t> other;       // any other fault that loses a frame (none expected)
  std::set<std::uint64_t> undelivered;  // sent, but still in the pty when it was pulled (or at exit)
};

fault_log parse_fault_log(const std::string& text) {
  fault_log f;
  std::istringstream in(text);
  std::string kind, detail;
  std::uint64_t counter = 0;
  while (in >> kind >> counter >> detail) {
    if (kind == "disconnect") f.unplugs.push_back(counter);
    else if (kind == "bitflip") f.bitflips.insert(counter);
    else if (kind == "drop") f.other.insert(counter);
    else if (kind == "undelivered") f.undelivered.insert(counter);
  }
  return f;
}

// "... (N frames lost unplugged)" from the emulator's summary line.
std::uint64_t frames_lost_unplugged(const std::string& sim_stderr) {
  const auto at = sim_stderr.find(" frames lost unplugged");
  if (at == std::string::npos) return 0;
  auto begin = sim_stderr.rfind('(', at);
  return begin == std::string::npos ? 0 : std::stoull(sim_stderr.substr(begin + 1, at - begin - 1));
}

TEST(DeviceUnplug, TheSessionContinuesTheGapIsExplicitAndEveryLostFrameIsCounted) {
  test::watchdog dog(100s, "DeviceUnplug.TheSessionContinues...");
  const auto dir = std::filesystem::temp_directory_path() / ("knotstreamd-unplug-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto link = dir / "dvmc", faults_path = dir / "faults.log", sim_err = dir / "sim.err", log = dir / "d.log";

  auto source = formats::load_recording(test::bundled_recording());
  ASSERT_TRUE(source.ok());
  const trajectory& t = *source;
  const std::uint64_t n = t.frames;  // the emulator streams each frame once: counters 0..n-1

  // Two unplugs of 300 ms (0.8 s and 1.6 s into the stream), a few bit flips; no fault in the
  // last frames, so the session's last frame arrives and ends the test.
  test::child_process sim(KNOTSTREAM_SIM_PATH,
                          {"-r", test::bundled_recording().string(), "--no-loop", "--encoding", "float32", "--link",
                           link.string(), "--serial", "SIM-UNPLUG", "--seed", "11", "--fault-after", "20",
                           "--fault-before", std::to_string(n - 100), "--disconnect-every", "0.8", "--disconnect-ms",
                           "300", "--bitflip", "0.01", "--fault-log", faults_path.string()},
                          {}, {(dir / "sim.out").string(), sim_err.string()});
  ASSERT_TRUE(eventually([&] { return std::filesystem::exists(link); }, 10s)) << read_text(sim_err);

  test::daemon_process daemon(KNOTSTREAMD_PATH,
                              {"--device", link.string(), "--baud", "3000000", "--port", "0", "--error-bound", "1mm",
                               "--sync-interval", "250ms", "--log-level", "info"},
                              log.string());
  ASSERT_TRUE(daemon.ready()) << read_text(log);
  const auto port = daemon.port;

  // The recorder: lossless delivery from the start of the session (the retention log holds it).
  test::test_client recorder(port);
  const auto welcome = recorder.handshake(protocol::role::recorder, {}, "unplug-test-recorder");
  recorder.send(protocol::subscribe{protocol::delivery::record, {}});
  auto reading = std::async(std::launch::async, [&] { return recorder.read_session(); });

  // Wait until every frame the emulator made is accounted for (delivered or dropped).
  std::map<std::string, double> stats;
  protocol::session_id later_session{};
  const bool all_in = eventually(
      [&] {
        stats = query_stats(port, &later_session);
        return stats["frames_in"] + stats["frames_dropped"] >= double(n);
      },
      60s, 100ms);
  ASSERT_TRUE(all_in) << "frames_in " << stats["frames_in"] << ", dropped " << stats["frames_dropped"] << "\n"
                      << read_text(log);
  // The recording ended (--no-loop): the driver restarts the silent stream after 2 s, and the
  // emulator refuses each start, so no frame follows (it used to send frame 0 once more each time).
  const auto refusals = [&] {
    const auto text = read_text(log);
    std::size_t k = 0;
    for (auto at = text.find("the recording ended"); at != std::string::npos; at = text.find("the recording ended", at + 1))
      ++k;
    return k;
  };
  ASSERT_TRUE(eventually([&] { return refusals() >= 2; }, 20s)) << read_text(log);
  stats = query_stats(port);
  EXPECT_EQ(stats["frames_in"] + stats["frames_dropped"], double(n)) << "frames after the end of the recording";
  EXPECT_NE(read_text(log).find("device refused start: not ready: the recording ended after " + std::to_string(n) +
                                " frames"),
            std::string::npos)
      << read_text(log);
  daemon.process().signal(SIGTERM);  // END to the recorder
  EXPECT_EQ(daemon.process().wait_exit(15s), 0) << read_text(log);
  const auto records = reading.get();
  sim.signal(SIGTERM);  // writes its fault log and summary
  EXPECT_EQ(sim.wait_exit(10s), 0);
  const auto faults = parse_fault_log(read_text(faults_path));
  const auto sim_summary = read_text(sim_err);
  EXPECT_NE(sim_summary.find("the recording ended after " + std::to_string(n) + " frames (--no-loop)"),
            std::string::npos)
      << sim_summary;
  ASSERT_EQ(faults.unplugs.size(), 2u) << sim_summary;
  ASSERT_TRUE(faults.other.empty());

  // One session, kept across both unplugs: the client that joined after them was welcomed into
  // the same session, the stream has one DESCRIPTOR and ends with the END of the shutdown.
  EXPECT_EQ(later_session, welcome.session);
  std::size_t descriptors = 0, disconnected = 0, connected = 0;
  std::set<std::uint64_t> dropped;  // session frame numbers in DROP records
  std::optional<codec::knot_decoder> decoder;
  std::uint64_t first_frame = 0;
  std::optional<protocol::end> end;
  std::uint64_t frame_end = 0;  // the last KNOTS.frame_end: every frame of the session is before it
  for (const auto& r : records) {
    ASSERT_FALSE(end.has_value()) << "records after END";
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) {
      ++descriptors;
      EXPECT_EQ(d->session, welcome.session);
      EXPECT_EQ(d->device_serial, "SIM-UNPLUG");
      auto dec = codec::knot_decoder::create(d->codec_descriptor);
      ASSERT_TRUE(dec.ok());
      decoder.emplace(std::move(*dec));
      first_frame = d->first_frame;
    } else if (const auto* s = std::get_if<protocol::sync>(&r.body)) {
      if (decoder && !decoder->apply_sync(s->state).ok()) ADD_FAILURE() << "bad SYNC";
    } else if (const auto* k = std::get_if<protocol::knots>(&r.body)) {
      ASSERT_TRUE(decoder.has_value());
      ASSERT_TRUE(decoder->decode_batch(k->payload).ok());
      frame_end = std::max(frame_end, k->frame_end);
    } else if (const auto* d = std::get_if<protocol::drop>(&r.body)) {
      for (auto f = d->frame_begin; f < d->frame_end; ++f) EXPECT_TRUE(dropped.insert(f).second) << "frame " << f << " dropped twice";
    } else if (const auto* e = std::get_if<protocol::device_event>(&r.body)) {
      disconnected += e->kind == protocol::device_event_kind::disconnected;
      connected += e->kind == protocol::device_event_kind::connected;
    } else if (const auto* e = std::get_if<protocol::end>(&r.body)) {
      end = *e;
    } else {
      EXPECT_FALSE(std::holds_alternative<protocol::skip>(r.body)) << "a recorder is never skipped";
    }
  }
  EXPECT_EQ(descriptors, 1u);
  ASSERT_TRUE(end.has_value()) << "no END";
  EXPECT_EQ(end->reason, protocol::end_reason::shutdown);
  EXPECT_EQ(first_frame, 0u);
  EXPECT_GE(disconnected, 2u);  // one per unplug (a stall-restart after the last frame may add one)
  EXPECT_GE(connected, 2u);

  // The frames the emulator did not send: each unplug swallows the frames due while its tty is
  // gone (the emulator's own count), the bit-flipped ones arrive with a bad CRC.
  // (An unplug of 300 ms at 240 Hz swallows 72 frames, or 73 when the frame due just as the tty
  // returns falls inside it: the emulator's start time decides the rounding.)
  const std::uint64_t unplugged = frames_lost_unplugged(sim_summary);
  const std::uint64_t per_unplug = 300 * 240 / 1000, per_unplug_max = per_unplug + 1;
  ASSERT_GE(unplugged, faults.unplugs.size() * per_unplug) << sim_summary;
  ASSERT_LE(unplugged, faults.unplugs.size() * per_unplug_max) << sim_summary;
  std::set<std::uint64_t> not_sent = faults.bitflips;
  for (auto c : faults.undelivered)
    if (c < n) not_sent.insert(c);  // (those after the last frame: at exit, none is)
  for (auto c : faults.unplugs) {
    for (std::uint64_t f = c; f < c + per_unplug; ++f) not_sent.insert(f);
  }
  // The frames the stream drops inside the unplugs are exactly as many as the emulator lost there.
  std::uint64_t dropped_in_unplugs = 0;
  for (auto c : faults.unplugs) {
    for (std::uint64_t f = c; f < c + per_unplug_max; ++f) dropped_in_unplugs += dropped.count(f) && !faults.bitflips.count(f);
  }
  EXPECT_EQ(dropped_in_unplugs, unplugged);
  // Every one of them is in a DROP record...
  std::size_t unreported = 0;
  for (auto f : not_sent) unreported += dropped.count(f) == 0;
  EXPECT_EQ(unreported, 0u) << "frames the emulator did not send but the stream does not say so";
  // ...and a DROP names no other frame: the last few the pty held when it was pulled are the
  // emulator's undelivered ones (it no longer counts them as sent).
  std::size_t in_flight = 0, unexplained = 0;
  for (auto f : dropped) {
    if (faults.undelivered.count(f)) ++in_flight;
    if (not_sent.count(f)) continue;
    bool in_unplug = false;
    for (auto c : faults.unplugs) in_unplug |= f >= c && f < c + per_unplug_max;  // counted above
    if (!in_unplug) ++unexplained;
  }
  EXPECT_EQ(unexplained, 0u) << "frames reported lost that the emulator sent";
  // Nothing lost silently: every frame of the session was delivered or is in a DROP, and the
  // counters say the same as the records; the session is the recording's n frames, no more.
  EXPECT_EQ(end->frames_dropped, dropped.size());
  EXPECT_EQ(end->frames_in + end->frames_dropped, frame_end - first_frame);
  EXPECT_EQ(frame_end, n);
  EXPECT_EQ(stats["frames_dropped"], double(dropped.size()));
  // The driver's own counters reached STATS: the dropped frames its decoder counted, and one CRC
  // error per bit flip it received (a flipped frame still in the pty when it was pulled never
  // reached it).
  EXPECT_EQ(stats["device.frames_dropped"] + stats["host_overflow_frames"], double(dropped.size()));
  std::size_t flips_received = 0;
  for (auto f : faults.bitflips) {
    flips_received += !faults.undelivered.count(f);
  }
  EXPECT_EQ(stats["crc_errors"], double(flips_received));
  EXPECT_GE(stats["device.disconnects"], 2.0);
  EXPECT_GE(stats["device.connects"], 3.0);
  EXPECT_EQ(stats["error_bound_mm"], k_bound_mm);
  EXPECT_GT(stats["max_error_mm"], 0.0);
  EXPECT_LE(stats["max_error_mm"], k_bound_mm);

  // Everywhere else the recording decodes within the bound of what the device sent (float32
  // frames: the recording's values exactly), and is missing exactly where the source is.
  ASSERT_TRUE(decoder.has_value());
  std::size_t compared = 0, beyond = 0, validity = 0, present_in_drop = 0;
  double worst = 0;
  for (std::uint64_t f = 0; f < n; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) {
      // The decoder counts frames from the DESCRIPTOR's first_frame.
      const auto s = decoder->sample(m, static_cast<std::int64_t>(f) - static_cast<std::int64_t>(first_frame));
      if (dropped.count(f)) {
        present_in_drop += s.has_value();
        continue;
      }
      const auto i = static_cast<std::size_t>(f);
      if (!t.is_valid(i, m)) {
        validity += s.has_value();
        continue;
      }
      if (!s) {
        ++validity;
        continue;
      }
      const double e = distance(*s, t.at(i, m));
      worst = std::max(worst, e);
      beyond += e > k_bound_mm * (1 + 1e-9);
      ++compared;
    }
  }
  EXPECT_EQ(beyond, 0u) << "worst " << worst << " mm";
  EXPECT_EQ(validity, 0u);
  EXPECT_EQ(present_in_drop, 0u) << "samples inside a dropped range";
  EXPECT_GT(compared, (n - dropped.size()) * t.marker_count() * 8 / 10);
  std::printf("unplugs at frames %llu and %llu: %llu frames lost unplugged (emulator), %zu bit flips; the stream "
              "drops %zu frames (%zu still in the pty when it was pulled), %zu disconnect / %zu connect events; "
              "crc_errors %.0f; %zu samples compared, worst %.4f mm (bound %.1f mm)\n",
              static_cast<unsigned long long>(faults.unplugs[0]), static_cast<unsigned long long>(faults.unplugs[1]),
              static_cast<unsigned long long>(unplugged), faults.bitflips.size(), dropped.size(), in_flight,
              disconnected, connected, stats["crc_errors"], compared, worst, k_bound_mm);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace knotstream
