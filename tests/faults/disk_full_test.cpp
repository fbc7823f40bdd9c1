// (e) The spool directory's disk fills up mid-session (a 128 KiB tmpfs), then gets room again
// (remounted larger). Capture goes on throughout: the recorder's recording is complete. STATS,
// STATUS= and the log say the spool failed; the spool's records are all the session's except
// exactly as many as the daemon reports lost (knotstream_spool_records_lost_total), and every
// spool file left reads as a session (no empty file per SYNC tried on the full disk).
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>

#include "fault_support.hpp"

namespace knotstream::faults {
namespace {

// A small tmpfs, unmounted at the end; `error` says why mounting failed.
struct small_tmpfs {
  std::filesystem::path dir;
  bool mounted = false;
  std::string error;
  explicit small_tmpfs(std::filesystem::path d, const char* size) : dir(std::move(d)) {
    std::filesystem::create_directories(dir);
    const std::string opts = std::string("size=") + size + ",mode=0700";
    mounted = ::mount("knotstream-faults", dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
    if (!mounted) error = std::strerror(errno);
  }
  bool resize(const char* size) const {
    const std::string opts = std::string("size=") + size + ",mode=0700";
    return ::mount("knotstream-faults", dir.c_str(), "tmpfs", MS_REMOUNT, opts.c_str()) == 0;
  }
  ~small_tmpfs() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

TEST(DiskFull, CaptureContinuesAndTheSpoolReportsExactlyWhatItLost) {
  KNOTSTREAM_REQUIRE_CORPUS();
  test::watchdog w(100s, "DiskFull.CaptureContinues...");
  temp_dir dir("disk-full");
  small_tmpfs fs(dir.path / "spool", "128k");
  if (!fs.mounted) {
    // A loop-mounted file system needs the same privilege (CAP_SYS_ADMIN) as tmpfs.
    GTEST_SKIP() << "cannot mount a 128 KiB tmpfs on the spool directory (" << fs.error
                 << "); run the fault suite as root (with CAP_SYS_ADMIN) to test a full disk";
  }
  const auto metrics_port = test::free_tcp_port();
  // Vicon Nexus gait, 311 points at 100 Hz (its own rate), looped: about 25 KB/s of spool.
  const auto path = corpus_file("RCH.08.c3d");
  const auto& source = load_source(path);
  daemon_process d(KNOTSTREAMD_PATH, {"--replay",         path.string(),
                    "--paced",          "true",
                    "--loop",           "true",
                    "--port",           "0",
                    "--metrics-port",   std::to_string(metrics_port),
                    "--spool",          fs.dir.string(),
                    "--flush-interval", "50ms",
                    "--rotate-bytes",   "32KiB",
                    "--sync-interval",  "200ms",
                    "--error-bound",    "1mm",
                    "--retention",      "60s",
                    "--log-level",      "info"},
                   dir / "daemon.log");
  ASSERT_TRUE(d.ready()) << read_text(dir / "daemon.log");
  auto rec = start_recorder(d.endpoint, dir / "rec.knrec");

  std::map<std::string, double> at_failure, st;
  const bool failed = eventually(
      [&] {
        at_failure = query_stats(d.port);
        return at_failure.count("spool.healthy") && at_failure["spool.healthy"] == 0.0;
      },
      40s, 100ms);
  ASSERT_TRUE(failed) << "the spool never reported the full disk; log:\n"
                      << read_text(dir / "daemon.log");
  std::printf("injected: a 128 KiB tmpfs under the spool; full after %.0f frames\n",
              at_failure["frames_in"]);
  // Capture goes on with the disk full (100 Hz: half a second of frames).
  EXPECT_TRUE(wait_until(
      [&] {
        st = query_stats(d.port);
        return st["frames_in"] > at_failure["frames_in"] + 50;
      },
      10s, "capture to go on with the disk full", 100ms))
      << "capture stalled on the full disk at " << st["frames_in"] << " frames";
  // (spool.healthy may already be 1 here: a small SYNC can still fit in the last free page of the
  // full tmpfs, and the spool is healthy again once a write has gone through.)
  // Room again: the spool writes again at the next SYNC.
  ASSERT_TRUE(fs.resize("16m"));
  EXPECT_TRUE(eventually(
      [&] {
        st = query_stats(d.port);
        return st["spool.healthy"] == 1.0;
      },
      10s))
      << "the spool did not recover after the disk got room";
  // It writes again: its files grow.
  const auto spool_bytes = [&] {
    std::uintmax_t n = 0;
    std::error_code ec;
    for (const auto& f : std::filesystem::directory_iterator(fs.dir, ec)) n += f.file_size(ec);
    return n;
  };
  const auto at_recovery = spool_bytes();
  EXPECT_TRUE(wait_until([&] { return spool_bytes() > at_recovery; }, 10s, "the recovered spool to write"));
  const auto metrics = http_get(metrics_port, "/metrics");
  const auto lost = metric_value(metrics, "knotstream_spool_records_lost_total");
  const auto errors = metric_value(metrics, "knotstream_spool_write_errors_total");
  ASSERT_TRUE(lost.has_value()) << metrics;
  d.process().signal(SIGTERM);
  EXPECT_EQ(d.process().wait_exit(10s), 0);
  EXPECT_EQ(rec->wait_exit(15s), 0);

  // The recording is whole: capture never waited for the disk.
  const auto records = recorded_session(dir / "rec.knrec");
  const auto all = by_seq(records);
  ASSERT_TRUE(contiguous_from_zero(all));
  const auto acc = account_replay(records, source);
  expect_nothing_lost_silently(acc, "the recording while the spool's disk was full");
  EXPECT_TRUE(acc.end.has_value());
  EXPECT_TRUE(acc.dropped.empty());

  // The spool holds every record but those it reports lost.
  std::set<std::uint64_t> spooled;
  std::uint64_t torn = 0;
  for (const auto& f : std::filesystem::directory_iterator(fs.dir)) {
    auto c = protocol::read_recording(read_bytes(f.path()));
    EXPECT_FALSE(c.failure.has_value()) << f.path() << ": " << c.failure->describe();
    torn += c.discarded_bytes;
    // No file is left that reads as nothing: each one the spool opened on the full disk and could
    // not write to is removed (issue #18, item 17).
    EXPECT_TRUE(!c.records.empty() && std::holds_alternative<protocol::descriptor>(c.records.front().body))
        << f.path() << " (" << std::filesystem::file_size(f.path()) << " bytes) does not start with a DESCRIPTOR";
    for (const auto& r : c.records) {
      if (auto s = protocol::session_seq(r.body)) {
        spooled.insert(*s);
        EXPECT_TRUE(all.count(*s) && test::same_record_or_bare(all.at(*s), r))
            << "spooled seq " << *s << " differs from the recording";
      }
    }
  }
  std::uint64_t missing = 0;
  for (const auto& [s, r] : all) missing += spooled.count(s) == 0;
  std::printf(
      "spool: %zu of %zu records on disk, %llu missing, reported lost %.0f, write errors %.0f, "
      "%llu torn bytes\n",
      spooled.size(), all.size(), static_cast<unsigned long long>(missing), *lost,
      errors.value_or(-1), static_cast<unsigned long long>(torn));
  EXPECT_GT(missing, 0u);
  EXPECT_EQ(double(missing), *lost) << "what the spool lost differs from what it reported lost";
  EXPECT_GE(errors.value_or(0), 1.0);
  // Said in the log and in the status line.
  const auto log = read_text(dir / "daemon.log");
  EXPECT_NE(log.find("spool: write failed (No space left on device)"), std::string::npos) << log;
  bool status_said = false;
  for (const auto& s : d.statuses())
    status_said |= s.find("spool FAILING: No space left on device") != std::string::npos ||
                   s.find("records lost earlier: No space left on device") != std::string::npos;
  EXPECT_TRUE(status_said) << "no STATUS= line reported the failing spool";
}

}  // namespace
}  // namespace knotstream::faults
