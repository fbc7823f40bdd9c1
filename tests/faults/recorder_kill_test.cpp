// (b) The recorder killed with SIGKILL again and again during a session and restarted with
// --append each time: the final recording equals an uninterrupted recorder's, record for record,
// and decodes within the bound of the source. (tests/daemon/process_test.cpp kills it once; this
// is the loop, with the decoded check.)
#include <gtest/gtest.h>

#include <random>

#include "fault_support.hpp"

namespace knotstream::faults {
namespace {

TEST(RecorderKill, KilledSixTimesTheRecordingStillEqualsAnUninterruptedOne) {
  KNOTSTREAM_REQUIRE_CORPUS();
  test::watchdog w(100s, "RecorderKill.KilledSixTimes...");
  temp_dir dir("recorder-kill");
  // Vicon Nexus upper body + box, 51 markers at 100 Hz: a 5.8 s session at its own rate.
  const auto path = corpus_file("Vicon.c3d");
  const auto& source = load_source(path);
  daemon_process d(KNOTSTREAMD_PATH, {"--replay", path.string(), "--paced", "true", "--loop", "false", "--port", "0",
                    "--error-bound", "1mm", "--retention", "60s", "--log-level", "warn"},
                   dir / "daemon.log");
  ASSERT_TRUE(d.ready()) << read_text(dir / "daemon.log");
  const std::string whole = dir / "whole.knrec", cut = dir / "cut.knrec";
  auto a = start_recorder(d.endpoint, whole);
  auto b = start_recorder(d.endpoint, cut);
  std::mt19937 rng(8);
  std::uniform_int_distribution<int> pause_ms(250, 700);
  int kills = 0;
  for (; kills < 6; ++kills) {
    // The fault: a kill at a random (seeded) moment of the session, not a wait for anything.
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms(rng)));
    b->signal(SIGKILL);
    ASSERT_EQ(b->wait_exit(5s), 128 + SIGKILL);
    b = start_recorder(d.endpoint, cut, /*append=*/true);
  }
  std::printf("injected: %d SIGKILLs of the recorder, each followed by a restart with --append\n",
              kills);
  EXPECT_EQ(a->wait_exit(30s), 0);
  EXPECT_EQ(b->wait_exit(30s), 0);
  d.process().signal(SIGTERM);
  EXPECT_EQ(d.process().wait_exit(10s), 0);

  const auto ra = recorded_session(whole), rb = recorded_session(cut);
  ASSERT_FALSE(ra.empty());
  EXPECT_TRUE(std::holds_alternative<protocol::end>(ra.back().body));
  EXPECT_EQ(ra.size(), rb.size());
  EXPECT_TRUE(ra == rb) << "the recording cut six times differs from the uninterrupted one";
  const auto acc = account_replay(rb, source);
  expect_nothing_lost_silently(acc, "resumed recording");
  ASSERT_TRUE(acc.end.has_value());
  EXPECT_EQ(acc.end->frames_in, source.frames);
  EXPECT_TRUE(acc.dropped.empty()) << "a replay loses nothing";
  EXPECT_EQ(acc.frame_end - acc.first_frame, source.frames);
}

}  // namespace
}  // namespace knotstream::faults
