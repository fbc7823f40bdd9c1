// The "in step" rule of version 2 (docs/protocol.md §9.3), on its own and as the recording's
// bookkeeping applies it to decoded records.
#include <gtest/gtest.h>

#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/step_state.hpp"

namespace knotstream::protocol {
namespace {

TEST(StepState, AFreshReaderIsNotInStepUntilItsSessionStarts) {
  step_state s;
  EXPECT_FALSE(s.in_step());
  EXPECT_FALSE(s.sync_may_be_bare(false));
  s.on_sync(false);  // a bare SYNC cannot start a decoder
  EXPECT_FALSE(s.in_step());
  s.on_descriptor(false);  // a new epoch of a session it was never in
  EXPECT_FALSE(s.in_step());
  s.on_descriptor(true);
  EXPECT_TRUE(s.in_step());
  EXPECT_TRUE(s.sync_may_be_bare(false));
  EXPECT_FALSE(s.sync_may_be_bare(true)) << "a seek point keeps its state for every reader";
}

TEST(StepState, ASkipEndsItUntilASyncWithAState) {
  step_state s;
  s.on_descriptor(true);
  s.on_sync(false);
  EXPECT_TRUE(s.in_step()) << "a bare SYNC changes nothing for a reader in step";
  s.on_skip();
  EXPECT_FALSE(s.in_step());
  EXPECT_FALSE(s.sync_may_be_bare(false));
  s.on_sync(false);
  s.on_descriptor(false);  // the same session's DESCRIPTOR again gives no codec state
  EXPECT_FALSE(s.in_step());
  s.on_sync(true);
  EXPECT_TRUE(s.in_step());
  EXPECT_TRUE(s.sync_may_be_bare(false));
}

TEST(StepState, ResetForgetsWhatTheReaderHad) {
  step_state s;
  s.on_descriptor(true);
  s.reset();
  EXPECT_FALSE(s.in_step());
  s.on_sync(true);
  EXPECT_TRUE(s.in_step());
}

// The recording's bookkeeping (writer and reader alike) tells new sessions from new epochs.
TEST(StepState, RecordingPositionAppliesItToRecords) {
  session_id a{};
  a[0] = 1;
  session_id b{};
  b[0] = 2;
  descriptor d;
  d.seq = 0;
  d.session = a;
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 50;
  d.labels = {"M0"};
  recording_position p;
  EXPECT_FALSE(p.step.in_step());
  p.account(d);
  EXPECT_TRUE(p.step.in_step());
  EXPECT_EQ(p.last_seek_frame, 50u);
  p.account(skip{1, 5, skip_reason::live_policy});
  EXPECT_FALSE(p.step.in_step());
  descriptor epoch2 = d;
  epoch2.seq = 5;
  epoch2.epoch = 2;
  p.account(epoch2);
  EXPECT_FALSE(p.step.in_step()) << "a new epoch of the same session";
  p.account(sync{6, 2, 60, {}});
  EXPECT_FALSE(p.step.in_step()) << "a bare SYNC";
  EXPECT_EQ(p.last_seek_frame, 50u);
  p.account(sync{7, 2, 60, {1, 2, 3}});
  EXPECT_TRUE(p.step.in_step());
  EXPECT_EQ(p.last_seek_frame, 60u);
  p.account(skip{8, 9, skip_reason::live_policy});
  descriptor other = d;
  other.seq = 9;
  other.session = b;
  other.first_frame = 7;
  p.account(other);
  EXPECT_TRUE(p.step.in_step()) << "a new session starts with a fresh decoder";
  EXPECT_EQ(p.last_seek_frame, 7u);
}

}  // namespace
}  // namespace knotstream::protocol
