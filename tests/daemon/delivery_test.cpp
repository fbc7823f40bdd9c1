#include "knotstream/daemon/delivery.hpp"

#include <gtest/gtest.h>

#include <random>

namespace knotstream::daemon {
namespace {

using clock_type = std::chrono::steady_clock;
using namespace std::chrono_literals;

shared_bytes payload(std::size_t n) { return std::make_shared<const std::vector<std::uint8_t>>(n, 0xAB); }

// A session: DESCRIPTOR at 0, then a SYNC every `sync_every` records, data in between.
struct session {
  retention_log log;
  clock_type::time_point now{};
  std::uint64_t seq = 0;
  std::size_t sync_every;

  session(clock_type::duration retention, std::uint64_t max_bytes, std::size_t every = 10)
      : log(retention, max_bytes), sync_every(every) {
    append(record_kind::descriptor, 50);
  }
  void append(record_kind kind, std::size_t size) {
    log.append(logged_record{seq++, kind, {}, 0, payload(size)}, now);
  }
  void tick(std::size_t records, std::size_t size = 100) {
    for (std::size_t i = 0; i < records; ++i) {
      const bool is_sync = (seq - 1) % sync_every == 0;
      append(is_sync ? record_kind::sync : record_kind::data, size);
      now += 10ms;
    }
  }
};

TEST(RetentionLog, TrimsByAgeAndSizeButKeepsNewestSyncAndDescriptor) {
  session s(1s, 2000);
  s.tick(95);  // 96 records, 100 bytes each after the descriptor
  EXPECT_EQ(s.log.next_seq(), 96u);
  EXPECT_LE(s.log.bytes(), 2000u + 100u * 10);  // budget, plus at most one sync interval
  ASSERT_TRUE(s.log.latest_sync().has_value());
  EXPECT_GE(s.log.first_seq(), 70u);
  EXPECT_LE(s.log.first_seq(), *s.log.latest_sync());
  ASSERT_NE(s.log.current_descriptor(), nullptr);
  EXPECT_EQ(s.log.current_descriptor()->seq, 0u);
  EXPECT_EQ(s.log.find(0), nullptr);
  EXPECT_EQ(s.log.bytes_from(s.log.next_seq() - 2), 200u);
  EXPECT_EQ(s.log.bytes_from(s.log.first_seq()), s.log.bytes());

  // Age alone: everything older than a second goes, except from the newest SYNC on.
  session t(1s, 1u << 30);
  t.tick(300);  // 3 s of records
  const auto first = t.log.find(t.log.first_seq());
  ASSERT_NE(first, nullptr);
  EXPECT_LE(t.now - first->logged_at, 1s + 10ms);
}

TEST(Delivery, RecorderStartsAtOldestSyncLiveAtNewestBothWithDescriptorFirst) {
  session s(60s, 1u << 30);
  s.tick(35);  // syncs at 1, 11, 21, 31
  auto rec = delivery_cursor::join(delivery_class::record, s.log);
  auto live = delivery_cursor::join(delivery_class::live, s.log);

  // Recorder: the session is whole from seq 1, so only the DESCRIPTOR precedes it, and there is
  // nothing to skip between them.
  auto a = rec.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_record>(a));
  EXPECT_EQ(std::get<send_record>(a).record->kind, record_kind::descriptor);
  rec.done(std::get<send_record>(a));
  a = rec.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_record>(a));
  EXPECT_EQ(std::get<send_record>(a).record->seq, 1u);

  // Live: the DESCRIPTOR (seq 0), then a late-join SKIP [1, 31), then the newest SYNC: strictly
  // increasing sequence numbers with the hole announced, as docs/protocol.md §6.1 requires.
  auto b = live.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_record>(b));
  EXPECT_EQ(std::get<send_record>(b).record->kind, record_kind::descriptor);
  live.done(std::get<send_record>(b));
  b = live.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_skip>(b));
  EXPECT_EQ(std::get<send_skip>(b).cause, skip_cause::late_join);
  EXPECT_EQ(std::get<send_skip>(b).seq_begin, 1u);
  EXPECT_EQ(std::get<send_skip>(b).seq_end, 31u);  // newest SYNC
  live.done(std::get<send_skip>(b));
  b = live.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_record>(b));
  EXPECT_EQ(std::get<send_record>(b).record->seq, 31u);
}

// Drain a cursor as a socket would, taking at most `budget` bytes now.
std::vector<delivery_action> drain(delivery_cursor& c, const retention_log& log, std::uint64_t budget,
                                   std::uint64_t limit, std::vector<std::uint64_t>& got) {
  std::vector<delivery_action> actions;
  std::uint64_t taken = 0;
  for (;;) {
    auto a = c.next(log, 0, limit);
    if (std::holds_alternative<wait>(a) || std::holds_alternative<read_spool>(a)) {
      actions.push_back(a);
      return actions;
    }
    if (auto* r = std::get_if<send_record>(&a)) {
      if (taken + r->record->size() > budget) return actions;
      taken += r->record->size();
      if (!r->resent) got.push_back(r->record->seq);
      c.done(*r);
    } else {
      c.done(std::get<send_skip>(a));
    }
    actions.push_back(a);
  }
}

TEST(Delivery, SlowLiveClientIsSkippedToASyncAndEveryRecordIsAccountedFor) {
  session s(60s, 1u << 30);
  s.tick(5);
  auto live = delivery_cursor::join(delivery_class::live, s.log);
  std::vector<std::uint64_t> got;
  const std::uint64_t start = live.next_seq();
  std::mt19937 rng(7);
  for (int round = 0; round < 200; ++round) {
    s.tick(8);
    drain(live, s.log, rng() % 3 == 0 ? 2000 : 150, 1500, got);  // often far too slow
  }
  drain(live, s.log, UINT64_MAX, 1500, got);
  EXPECT_GT(live.counters().skips, 0u);
  EXPECT_EQ(live.next_seq(), s.log.next_seq());
  // What it received plus what it was told it skipped is exactly the session after its start.
  EXPECT_EQ(got.size() + live.counters().records_skipped, s.log.next_seq() - start);
  for (std::size_t i = 1; i < got.size(); ++i) EXPECT_LT(got[i - 1], got[i]);
}

TEST(Delivery, RecorderIsNeverSkippedAndIsSentToTheSpoolWhenRetentionRunsOut) {
  session s(1s, 1u << 30);
  auto rec = delivery_cursor::join(delivery_class::record, s.log);
  std::vector<std::uint64_t> got;
  s.tick(20);
  drain(rec, s.log, UINT64_MAX, 1 << 20, got);
  ASSERT_EQ(got.back(), s.log.next_seq() - 1);
  // The recorder stops reading; its queue is full: it waits, it is not skipped.
  s.tick(20);
  EXPECT_TRUE(std::holds_alternative<wait>(rec.next(s.log, 1 << 20, 1 << 20)));
  // It falls further behind than the retention: the spool has to serve it.
  s.tick(300);
  auto a = rec.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<read_spool>(a));
  EXPECT_EQ(std::get<read_spool>(a).seq, got.back() + 1);
  EXPECT_EQ(rec.counters().skips, 0u);
  // Without a spool the loss is explicit: a SKIP to the oldest retained SYNC.
  auto gone = rec.expire(s.log);
  EXPECT_EQ(gone.seq_begin, got.back() + 1);
  EXPECT_EQ(gone.seq_end, *s.log.oldest_sync());
  EXPECT_EQ(gone.cause, skip_cause::expired);
}

TEST(Delivery, ResumeContinuesRightAfterTheLastRecordReceived) {
  session s(60s, 1u << 30);
  s.tick(40);
  auto c = delivery_cursor::resume(delivery_class::record, 17, s.log);
  auto a = c.next(s.log, 0, 1 << 20);
  ASSERT_TRUE(std::holds_alternative<send_record>(a));
  EXPECT_EQ(std::get<send_record>(a).record->seq, 18u);
  EXPECT_FALSE(std::get<send_record>(a).resent);
}

}  // namespace
}  // namespace knotstream::daemon
