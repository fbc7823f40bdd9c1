#include "knotstream/session/session_pipeline.hpp"

#include <gtest/gtest.h>

#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/session_check.hpp"
#include "knotstream/test/frames.hpp"

namespace knotstream::session {
namespace {

source_identity identity_of(const trajectory& t) {
  auto id = source_identity::of(t);
  id.device_model = "replay";
  id.device_serial = "test";
  return id;
}

using test::frame_of;

// The wire bytes of the pipeline's records, decoded as a client would.
std::vector<protocol::record> parse(const std::vector<logged_record>& recs) {
  std::vector<std::uint8_t> bytes;
  for (const auto& r : recs) bytes.insert(bytes.end(), r.bytes->begin(), r.bytes->end());
  protocol::record_decoder dec(protocol::decoder_options{false, protocol::k_max_body_length, true});
  std::vector<protocol::record> out;
  auto res = dec.feed(bytes, out);
  EXPECT_NE(res.status, protocol::decode_status::error) << (res.failure ? res.failure->describe() : "");
  EXPECT_EQ(out.size(), recs.size());
  return out;
}

struct fixture {
  trajectory t;
  fixture() {
    auto r = formats::load_recording(test::bundled_recording());
    if (!r) throw std::runtime_error(r.err().describe());
    t = std::move(*r);
  }
};

TEST(SessionPipeline, BundledRecordingDecodesWithinTheBoundWithGapsWhereTheSourceHasThem) {
  fixture fx;
  pipeline_config pc;
  pc.error_bound_mm = 2.0;
  pc.sync_interval = std::chrono::milliseconds(500);
  auto p = session_pipeline::create(pc, identity_of(fx.t));
  ASSERT_TRUE(p.ok()) << p.err().message;
  std::vector<logged_record> recs;
  for (std::size_t i = 0; i < fx.t.frames; ++i) p->push(frame_of(fx.t, i, 1000 + i), 0, recs);
  p->finish(protocol::end_reason::source_ended, recs);

  // Numbered once, consecutively, and classified for delivery.
  for (std::size_t i = 0; i < recs.size(); ++i) EXPECT_EQ(recs[i].seq, i);
  EXPECT_EQ(recs[0].kind, record_kind::descriptor);
  EXPECT_EQ(recs[1].kind, record_kind::sync);

  auto records = parse(recs);
  auto d = test::decode_session(records);
  ASSERT_TRUE(d.ended);
  EXPECT_EQ(d.first_frame, 1000u);
  EXPECT_GE(d.syncs, 5u);  // 2.75 s at one per 0.5 s
  EXPECT_GT(d.gaps, 0u);   // 14 of its markers have gaps
  EXPECT_EQ(d.drops, 0u);
  EXPECT_EQ(d.end->frames_in, fx.t.frames);
  EXPECT_EQ(d.end->frames_dropped, 0u);
  const auto n = test::expect_matches(d, fx.t, 2.0);
  EXPECT_GT(n, fx.t.frames * fx.t.marker_count() * 9 / 10);
  EXPECT_GT(p->counters().payload_ratio(), 1.0);
  EXPECT_EQ(p->counters().frames_in, fx.t.frames);
}

TEST(SessionPipeline, MaxErrorIsTheMeasuredWorstSampleNotTheBound) {
  fixture fx;
  for (const double bound : {0.5, 2.0, 10.0}) {
    pipeline_config pc;
    pc.error_bound_mm = bound;
    auto p = session_pipeline::create(pc, identity_of(fx.t));
    ASSERT_TRUE(p.ok()) << p.err().message;
    std::vector<logged_record> recs;
    EXPECT_EQ(p->counters().max_error_mm, 0.0);
    for (std::size_t i = 0; i < fx.t.frames; ++i) p->push(frame_of(fx.t, i, i), 0, recs);
    p->finish(protocol::end_reason::source_ended, recs);
    auto d = test::decode_session(parse(recs));
    ASSERT_TRUE(d.ended) << d.error;
    // What a client reconstructs, measured here, against what the pipeline reports.
    double worst = 0;
    for (std::size_t f = 0; f < fx.t.frames; ++f) {
      for (std::size_t m = 0; m < fx.t.marker_count(); ++m) {
        const auto r = d.decoder->sample(m, static_cast<std::int64_t>(f));
        if (fx.t.is_valid(f, m) && r) worst = std::max(worst, distance(*r, fx.t.at(f, m)));
      }
    }
    const double reported = p->counters().max_error_mm;
    EXPECT_GT(reported, 0.0) << bound;
    EXPECT_LE(reported, bound) << bound;
    // The encoder works close to the bound, so the check that this is a measurement is that it
    // is what the decoded samples show.
    EXPECT_NEAR(reported, worst, 1e-6 * bound) << bound;
  }
}

TEST(SessionPipeline, LateJoinerDecodesFromAnySyncOnward) {
  fixture fx;
  pipeline_config pc;
  pc.sync_interval = std::chrono::milliseconds(250);
  auto p = session_pipeline::create(pc, identity_of(fx.t));
  ASSERT_TRUE(p.ok());
  std::vector<logged_record> recs;
  for (std::size_t i = 0; i < fx.t.frames; ++i) p->push(frame_of(fx.t, i, i), 0, recs);
  p->finish(protocol::end_reason::source_ended, recs);
  auto all = parse(recs);
  // Start at the third SYNC: DESCRIPTOR, a SKIP for the hole, then from the SYNC on.
  std::size_t syncs = 0, at = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (std::holds_alternative<protocol::sync>(all[i].body) && ++syncs == 3) {
      at = i;
      break;
    }
  }
  ASSERT_GT(at, 0u);
  const auto sync_frame = std::get<protocol::sync>(all[at].body).frame;
  std::vector<protocol::record> late{all[0]};
  late.push_back(protocol::record{0, protocol::skip{1, *protocol::session_seq(all[at].body), protocol::skip_reason::late_join}});
  late.insert(late.end(), all.begin() + static_cast<std::ptrdiff_t>(at), all.end());
  auto d = test::decode_session(late);
  ASSERT_TRUE(d.ended) << d.error;
  auto full = test::decode_session(all);
  ASSERT_TRUE(full.ended) << full.error;
  // From the SYNC on, the late joiner reconstructs what a client there from the start does, bit
  // for bit; each channel from its first knot after the SYNC (the codec's sync state starts runs
  // there), which is most of what follows.
  std::size_t same = 0, valid_after = 0;
  for (std::size_t f = static_cast<std::size_t>(sync_frame); f < fx.t.frames; ++f) {
    for (std::size_t m = 0; m < fx.t.marker_count(); ++m) {
      valid_after += fx.t.is_valid(f, m) ? 1 : 0;
      const auto a = d.decoder->sample(m, static_cast<std::int64_t>(f));
      if (!a) continue;
      const auto b = full.decoder->sample(m, static_cast<std::int64_t>(f));
      ASSERT_TRUE(b.has_value());
      EXPECT_EQ(*a, *b);
      ++same;
    }
  }
  EXPECT_GT(same, valid_after * 8 / 10);
}

TEST(SessionPipeline, CounterJumpIsAnExplicitDropAndTheSessionGoesOn) {
  fixture fx;
  auto p = session_pipeline::create(pipeline_config{}, identity_of(fx.t));
  ASSERT_TRUE(p.ok());
  std::vector<logged_record> recs;
  for (std::size_t i = 0; i < 100; ++i) p->push(frame_of(fx.t, i, i), 0, recs);
  for (std::size_t i = 110; i < 200; ++i) p->push(frame_of(fx.t, i, i), 0, recs);  // 10 lost
  p->device_event(protocol::device_event_kind::disconnected, "unplugged", recs);
  // The device comes back with its counter restarted: numbering goes on after the last frame.
  for (std::size_t i = 200; i < 300; ++i) p->push(frame_of(fx.t, i, i - 200), 0, recs);
  // The device says frames 100..110 (its numbers) are lost before sending 110: one DROP, not two.
  p->dropped(100, 110, protocol::drop_reason::device_reported, recs);
  for (std::size_t i = 310; i < 320; ++i) p->push(frame_of(fx.t, i, i - 200), 0, recs);
  p->finish(protocol::end_reason::shutdown, recs);
  auto all = parse(recs);
  std::vector<protocol::drop> drops;
  bool disconnected = false;
  for (const auto& r : all) {
    if (auto* d = std::get_if<protocol::drop>(&r.body)) drops.push_back(*d);
    if (auto* e = std::get_if<protocol::device_event>(&r.body)) disconnected |= e->kind == protocol::device_event_kind::disconnected;
  }
  ASSERT_EQ(drops.size(), 2u);
  EXPECT_EQ(drops[0].frame_begin, 100u);
  EXPECT_EQ(drops[0].frame_end, 110u);
  EXPECT_EQ(drops[0].reason, protocol::drop_reason::counter_jump);
  EXPECT_EQ(drops[1].frame_begin, 300u);  // device frames 100..110 after the restart
  EXPECT_EQ(drops[1].frame_end, 310u);
  EXPECT_EQ(drops[1].reason, protocol::drop_reason::device_reported);
  EXPECT_TRUE(disconnected);
  EXPECT_EQ(p->counters().frames_dropped, 20u);
  EXPECT_EQ(p->counters().frames_in, 300u);
  auto d = test::decode_session(all);
  EXPECT_TRUE(d.ended) << d.error;
  EXPECT_TRUE(d.error.empty()) << d.error;
}

TEST(SessionPipeline, FramesOfTheWrongShapeAreCountedNotEncoded) {
  fixture fx;
  auto p = session_pipeline::create(pipeline_config{}, identity_of(fx.t));
  ASSERT_TRUE(p.ok());
  std::vector<logged_record> recs;
  p->push(frame_of(fx.t, 0, 0), 0, recs);
  p->push(frame_of(fx.t, 1, 1), 0, recs);
  frame bad = frame_of(fx.t, 2, 2);
  bad.positions_mm.pop_back();
  bad.status.pop_back();
  p->push(bad, 0, recs);
  EXPECT_EQ(p->counters().invalid_frames, 1u);
  EXPECT_EQ(p->counters().frames_in, 2u);
}

TEST(SessionPipeline, RefusesSourcesWithoutMarkersOrRate) {
  EXPECT_FALSE(session_pipeline::create(pipeline_config{}, [] { source_identity id; id.rate_hz = 100; return id; }()).ok());
  EXPECT_FALSE(session_pipeline::create(pipeline_config{}, [] { source_identity id; id.labels = {"a"}; return id; }()).ok());
}

}  // namespace
}  // namespace knotstream::session
