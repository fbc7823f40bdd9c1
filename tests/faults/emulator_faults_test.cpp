// (a) Device faults at 1000 Hz: knotstream-sim on a pty with garbage, bit flips (CRC errors),
// dropped frames, stalls and unplugs switched on and seeded -> knotstreamd's serial source ->
// `knotstream record`. The emulator's fault log says what it injected; the recording must report
// exactly those losses (DROP ranges, device events), and every delivered sample is within the
// bound of what the device sent.
#include <gtest/gtest.h>

#include <sstream>

#include "fault_support.hpp"
#include "knotstream/packets/messages.hpp"

namespace knotstream::faults {
namespace {

constexpr unsigned k_rate_hz = 1000;
constexpr std::uint64_t k_fault_before = 5000;  // faults in the first 5 s of frames, then clean
constexpr std::uint64_t k_stop_after = 6500;    // frames the daemon has seen when the test stops it

struct fault_log {
  std::set<std::uint64_t> dropped, bitflipped, undelivered;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> unplugs;  // counter, ms
  std::uint64_t garbage_bytes = 0, stalls = 0;
};

fault_log parse_fault_log(const std::string& path) {
  fault_log f;
  std::istringstream in(read_text(path));
  std::string kind, detail;
  std::uint64_t counter = 0;
  while (in >> kind >> counter >> detail) {
    const auto value = [&] { return std::stoull(detail.substr(detail.find('=') + 1)); };
    if (kind == "drop")
      f.dropped.insert(counter);
    else if (kind == "bitflip")
      f.bitflipped.insert(counter);
    else if (kind == "undelivered")
      f.undelivered.insert(counter);
    else if (kind == "disconnect")
      f.unplugs.emplace_back(counter, value());
    else if (kind == "garbage")
      f.garbage_bytes += value();
    else if (kind == "stall")
      f.stalls += 1;
  }
  return f;
}

// The emulator and the daemon on its serial source, a recorder on the daemon; runs until the
// daemon has seen k_stop_after frames, then SIGTERM (END to the recorder), then the emulator
// stops and writes its fault log.
struct emulated_session {
  temp_dir dir{"emulator"};
  std::map<std::string, double> stats;  // the daemon's STATS just before it was stopped
  std::vector<std::string> statuses;
  int recorder_exit = -1;

  void run() {
    const std::string sim_out = dir / "sim.out";
    child_process sim(KNOTSTREAM_SIM_EXE,
                      {"-r",
                       test::bundled_recording().string(),
                       "--baud",
                       "3000000",
                       "--link",
                       dir / "tty",
                       "--seed",
                       "20261213",
                       "--fault-after",
                       "200",
                       "--fault-before",
                       std::to_string(k_fault_before),
                       "--garbage",
                       "0.01",
                       "--bitflip",
                       "0.004",
                       "--drop",
                       "0.005",
                       "--stall",
                       "0.0006",
                       "--stall-ms",
                       "40",
                       "--disconnect-every",
                       "1.5",
                       "--disconnect-ms",
                       "200",
                       "--fault-log",
                       dir / "faults.log"},
                      {}, {sim_out, dir / "sim.err"});
    ASSERT_TRUE(eventually([&] { return std::filesystem::exists(dir.path / "tty"); }, 10s))
        << "no emulator tty";
    {
      std::ofstream cfg(dir / "knotstreamd.toml");
      cfg << "[source]\nkind = \"serial\"\ndevice = \"" << (dir / "tty") << "\"\nbaud = 3000000\n"
          << "device_rate_hz = " << k_rate_hz << "\n";
    }
    daemon_process d(KNOTSTREAMD_PATH, {"-c", dir / "knotstreamd.toml", "--port", "0", "--error-bound", "1mm",
                      "--log-level", "info"},
                     dir / "daemon.log");
    ASSERT_TRUE(d.ready()) << read_text(dir / "daemon.log");
    auto rec = start_recorder(d.endpoint, dir / "rec.knrec");
    const bool reached = eventually(
        [&] {
          stats = query_stats(d.port);
          return stats["frames_in"] + stats["frames_dropped"] >= double(k_stop_after);
        },
        60s, 250ms);
    ASSERT_TRUE(reached) << "the daemon saw " << stats["frames_in"] << " frames; log:\n"
                         << read_text(dir / "daemon.log");
    d.process().signal(SIGTERM);
    EXPECT_EQ(d.process().wait_exit(15s), 0);
    recorder_exit = rec->wait_exit(15s);
    statuses = d.statuses();
    sim.signal(SIGTERM);
    EXPECT_EQ(sim.wait_exit(10s), 0);
  }
};

TEST(EmulatorFaults, EveryInjectedLossIsReportedAndEveryDeliveredSampleIsWithinTheBound) {
  test::watchdog w(100s, "EmulatorFaults.EveryInjectedLossIsReported...");
  emulated_session s;
  s.run();
  if (HasFatalFailure()) return;
  EXPECT_EQ(s.recorder_exit, 0);
  const auto faults = parse_fault_log(s.dir / "faults.log");
  const auto records = recorded_session(s.dir / "rec.knrec");
  const auto a = account(records, bundled(), std::uint64_t{0}, [](const vec3& v) {
    using packets::encoding;
    return vec3{*packets::representable(v.x, encoding::int32_centi_mm),
                *packets::representable(v.y, encoding::int32_centi_mm),
                *packets::representable(v.z, encoding::int32_centi_mm)};
  });
  // What was injected (the test says it, so a failure reads with the numbers).
  std::printf(
      "injected: %zu dropped frames, %zu bit flips, %zu unplugs, %llu garbage bytes, %llu stalls; "
      "recording: frames %llu..%llu, %zu frames in DROP records, %llu delivered\n",
      faults.dropped.size(), faults.bitflipped.size(), faults.unplugs.size(),
      static_cast<unsigned long long>(faults.garbage_bytes),
      static_cast<unsigned long long>(faults.stalls),
      static_cast<unsigned long long>(a.first_frame), static_cast<unsigned long long>(a.frame_end),
      a.dropped.size(), static_cast<unsigned long long>(a.delivered));
  ASSERT_GT(faults.dropped.size(), 5u);
  ASSERT_GT(faults.bitflipped.size(), 5u);
  ASSERT_GE(faults.unplugs.size(), 2u);
  ASSERT_GT(faults.garbage_bytes, 0u);
  ASSERT_TRUE(a.end.has_value()) << "no END";
  ASSERT_GE(a.frame_end, k_fault_before) << "the recording stops before the faults do";

  expect_nothing_lost_silently(a, "serial session");
  // Every frame the emulator did not send intact is in a DROP record...
  std::size_t unreported = 0;
  for (const auto& set : {faults.dropped, faults.bitflipped}) {
    for (auto c : set) unreported += c >= a.first_frame && c < a.frame_end && !a.dropped.count(c);
  }
  EXPECT_EQ(unreported, 0u);
  // ...and every other reported loss lies in an unplug: from the frame the unplug began with to
  // the first frame after the tty came back (the emulator counts on while unplugged).
  const auto per_ms = double(k_rate_hz) / 1000.0;
  // The last few frames still in the pty when it was pulled are lost with it: the emulator counts
  // them undelivered (not sent), one fault log line each.
  std::size_t unexplained = 0, in_unplugs = 0, in_flight = 0;
  for (auto f : a.dropped) {
    if (faults.dropped.count(f) || faults.bitflipped.count(f)) continue;
    if (faults.undelivered.count(f)) {
      ++in_flight;
      continue;
    }
    bool in = false;
    for (const auto& [c, ms] : faults.unplugs) in |= f >= c && f < c + std::uint64_t(double(ms) * per_ms) + 1;
    (in ? in_unplugs : unexplained) += 1;
  }
  EXPECT_EQ(unexplained, 0u) << "frames reported lost that the emulator did not lose";
  std::size_t undelivered_unreported = 0;
  for (auto c : faults.undelivered) undelivered_unreported += c >= a.first_frame && c < a.frame_end && !a.dropped.count(c);
  EXPECT_EQ(undelivered_unreported, 0u) << "frames the emulator did not deliver but the stream does not say so";
  std::uint64_t unplugged = 0;
  for (const auto& [c, ms] : faults.unplugs) unplugged += std::uint64_t(double(ms) * per_ms);
  EXPECT_EQ(in_unplugs, unplugged) << "the frames of each unplug are reported";
  // Each unplug reached the recording as a device event.
  std::size_t disconnected = 0;
  for (const auto& e : a.device_events)
    disconnected += e.kind == protocol::device_event_kind::disconnected;
  EXPECT_EQ(disconnected, faults.unplugs.size());
  // STATS agrees with the recording.
  EXPECT_EQ(s.stats["frames_dropped"], double(a.dropped_sum));
}

// The daemon's STATS crc_errors counts the packets the device sent with a bad CRC (the drivers'
// crc_failures; at commit 82dcbe0 knotstreamd reported 0 here).
TEST(EmulatorFaults, StatsCountTheCrcErrorsInjected) {
  test::watchdog w(100s, "EmulatorFaults.StatsCountTheCrcErrorsInjected");
  emulated_session s;
  s.run();
  if (HasFatalFailure()) return;
  const auto faults = parse_fault_log(s.dir / "faults.log");
  ASSERT_GT(faults.bitflipped.size(), 5u);
  std::printf("injected %zu bit flips; STATS crc_errors %.0f\n", faults.bitflipped.size(),
              s.stats["crc_errors"]);
  EXPECT_EQ(s.stats["crc_errors"], double(faults.bitflipped.size()));
  // The garbage the emulator wrote between packets is in device.bytes_skipped (with the bytes of
  // packets whose header a bit flip broke, and of packets cut by an unplug).
  std::printf("injected %llu garbage bytes; STATS device.bytes_skipped %.0f\n",
              static_cast<unsigned long long>(faults.garbage_bytes), s.stats["device.bytes_skipped"]);
  EXPECT_GT(faults.garbage_bytes, 0u);
  EXPECT_GE(s.stats["device.bytes_skipped"], double(faults.garbage_bytes));
}

}  // namespace
}  // namespace knotstream::faults
