// stall_watch: a client is stalled when bytes wait for its acknowledgement for the timeout, and
// only then; time is an argument, so the rule is tested without sockets or clocks.
#include "knotstream/daemon/stall_watch.hpp"

#include <gtest/gtest.h>

namespace knotstream::daemon {
namespace {

using namespace std::chrono_literals;
using tp = stall_watch::clock_type::time_point;

const tp k_t0 = tp{} + 100s;
constexpr auto k_timeout = 1s;

TEST(StallWatch, OutstandingBytesWithoutProgressStallAfterTheTimeout) {
  stall_watch w;
  w.sample(k_t0, 5000, 0);
  EXPECT_FALSE(w.stalled(k_t0 + 999ms, k_timeout));
  w.sample(k_t0 + 600ms, 9000, 0);  // more queued, none acknowledged: still waiting since k_t0
  EXPECT_TRUE(w.stalled(k_t0 + 1s, k_timeout));
  EXPECT_EQ(w.waiting_since(), k_t0);
}

TEST(StallWatch, AcknowledgementProgressRestartsTheWait) {
  stall_watch w;
  w.sample(k_t0, 5000, 0);
  // A slow client: something acknowledged at every sample, bytes always outstanding.
  for (int i = 1; i <= 20; ++i) {
    const auto now = k_t0 + i * 400ms;
    w.sample(now, 5000, std::uint64_t(i) * 100);
    EXPECT_FALSE(w.stalled(now + 999ms, k_timeout)) << i;
  }
  // Then it stops acknowledging.
  const auto last = k_t0 + 20 * 400ms;
  w.sample(last + 400ms, 5000, 2000);
  EXPECT_FALSE(w.stalled(last + 999ms, k_timeout));
  EXPECT_TRUE(w.stalled(last + 1s, k_timeout));
}

TEST(StallWatch, NothingOutstandingIsNeverAStall) {
  stall_watch w;
  w.sample(k_t0, 0, 0);
  EXPECT_FALSE(w.stalled(k_t0 + 1h, k_timeout));
  // Outstanding, then all acknowledged and nothing left: the wait ends.
  w.sample(k_t0 + 1s, 300, 0);
  w.sample(k_t0 + 2s, 0, 300);
  EXPECT_FALSE(w.stalled(k_t0 + 10s, k_timeout));
  EXPECT_FALSE(w.waiting_since().has_value());
  // Outstanding without progress, then drained without an acknowledgement count change (a
  // kernel that does not say): not a stall either.
  w.sample(k_t0 + 11s, 50, 300);
  w.sample(k_t0 + 11s + 500ms, 0, 300);
  EXPECT_FALSE(w.stalled(k_t0 + 20s, k_timeout));
}

TEST(StallWatch, TheWaitStartsWhenBytesFirstWaitAfterProgress) {
  stall_watch w;
  w.sample(k_t0, 100, 0);
  w.sample(k_t0 + 5s, 0, 100);  // all acknowledged
  w.sample(k_t0 + 9s, 0, 100);  // idle
  w.sample(k_t0 + 10s, 40, 100);  // new bytes wait from here, not from the last progress
  EXPECT_FALSE(w.stalled(k_t0 + 10s + 999ms, k_timeout));
  EXPECT_TRUE(w.stalled(k_t0 + 11s, k_timeout));
}

}  // namespace
}  // namespace knotstream::daemon
