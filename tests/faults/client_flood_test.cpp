// (f) A client flood while a recorder records: hundreds of connections opening and closing, some
// sending garbage, some half-way through the handshake, some subscribing and vanishing. The
// recording is complete (every record, END, within the bound), and the daemon is fine after.
#include <gtest/gtest.h>

#include <atomic>

#include "fault_support.hpp"

namespace knotstream::faults {
namespace {

struct flood_counts {
  std::atomic<int> opened{0}, garbage{0}, handshakes{0}, subscribed{0}, refused{0};
};

// One flood connection of kind i % 5.
void flood_one(std::uint16_t port, int i, flood_counts& n) {
  try {
    test::test_client c(port);
    c.set_timeout(2s);
    n.opened += 1;
    switch (i % 5) {
      case 0:
        break;  // open and close at once
      case 1:   // garbage instead of the preamble
        (void)c.next();
        c.send_bytes(std::vector<std::uint8_t>(97, static_cast<std::uint8_t>(i)));
        n.garbage += 1;
        break;
      case 2: {  // a preamble, then a record header announcing an absurd length
        (void)c.next();
        c.send_preamble();
        c.send_bytes({0x02, 0x00, 0x00, 0x00, 0xff, 0xff, 0xff, 0x7f, 1, 2, 3});
        n.garbage += 1;
        break;
      }
      case 3:  // a viewer that subscribes live, reads a little, leaves
        c.handshake(protocol::role::viewer, {}, "flood-viewer");
        n.handshakes += 1;
        c.send(protocol::subscribe{protocol::delivery::live, {}});
        for (int k = 0; k < 3; ++k) (void)c.next();
        n.subscribed += 1;
        break;
      case 4:  // a recorder that subscribes and then never reads again before closing
        c.handshake(protocol::role::recorder, {}, "flood-recorder");
        n.handshakes += 1;
        c.send(protocol::subscribe{protocol::delivery::record, {}});
        n.subscribed += 1;
        break;
    }
    c.close();
  } catch (const std::exception&) {
    n.refused += 1;  // e.g. ERROR too_many_clients: fine, as long as the recorder is served
  }
}

TEST(ClientFlood, HundredsOfConnectionsComingAndGoingLeaveTheRecordingComplete) {
  KNOTSTREAM_REQUIRE_CORPUS();
  test::watchdog w(100s, "ClientFlood.HundredsOfConnections...");
  temp_dir dir("client-flood");
  // Walking, 29 markers at 240 Hz: a 4.0 s session at its own rate, to flood.
  const auto path = corpus_file("marche281.c3d");
  const auto& source = load_source(path);
  daemon_process d(KNOTSTREAMD_PATH, {"--replay", path.string(), "--paced", "true", "--loop", "false", "--port", "0",
                    "--error-bound", "1mm", "--max-clients", "64", "--log-level", "warn"},
                   dir / "daemon.log");
  ASSERT_TRUE(d.ready()) << read_text(dir / "daemon.log");
  auto rec = start_recorder(d.endpoint, dir / "rec.knrec");
  // The recorder holds its place before the flood (the STATS client is the other one).
  ASSERT_TRUE(wait_until([&] { return query_stats(d.port)["clients"] >= 2.0; }, 10s,
                         "the recorder to connect", 100ms));
  flood_counts n;
  constexpr int k_threads = 4, k_per_thread = 100;
  std::vector<std::thread> flood;
  for (int t = 0; t < k_threads; ++t) {
    flood.emplace_back([&, t] {
      for (int i = 0; i < k_per_thread; ++i) flood_one(d.port, t * k_per_thread + i, n);
    });
  }
  for (auto& t : flood) t.join();
  std::printf(
      "injected: %d connections (%d refused), %d with garbage, %d handshakes, %d subscriptions "
      "abandoned\n",
      n.opened.load(), n.refused.load(), n.garbage.load(), n.handshakes.load(),
      n.subscribed.load());
  EXPECT_EQ(n.opened.load() + n.refused.load(), k_threads * k_per_thread);
  EXPECT_GE(n.opened.load(), 300);
  EXPECT_GE(n.subscribed.load(), 100);
  EXPECT_EQ(rec->wait_exit(30s), 0);
  // The daemon is fine after: it answers STATS and the flood's connections are gone.
  std::map<std::string, double> st;
  EXPECT_TRUE(eventually(
      [&] {
        st = query_stats(d.port);
        return !st.empty() && st["clients"] <= 1.0;  // the STATS client itself
      },
      10s))
      << st["clients"] << " clients still connected";
  d.process().signal(SIGTERM);
  EXPECT_EQ(d.process().wait_exit(10s), 0);

  const auto records = recorded_session(dir / "rec.knrec");
  const auto all = by_seq(records);
  EXPECT_TRUE(contiguous_from_zero(all));
  for (const auto& r : records)
    EXPECT_FALSE(std::holds_alternative<protocol::skip>(r.body)) << "the recorder was skipped";
  const auto acc = account_replay(records, source);
  expect_nothing_lost_silently(acc, "the recording under the flood");
  ASSERT_TRUE(acc.end.has_value());
  EXPECT_EQ(acc.end->frames_in, source.frames);
  EXPECT_EQ(acc.frame_end - acc.first_frame, source.frames);
}

}  // namespace
}  // namespace knotstream::faults
