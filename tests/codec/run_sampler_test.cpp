// run_sampler gives, bit for bit, what knot_decoder::sample gives, on real recordings, for the
// live codec (with gaps: runs that end and start again) and the offline (natural spline) kind.
#include <gtest/gtest.h>

#include <cstring>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/run_sampler.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/test/corpus.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {
bool same_bits(const vec3& a, const vec3& b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

TEST(RunSampler, WalkingTheRunsGivesTheDecodersSamplesBitForBit) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const char* name : {"Walking_Hybrid_2.c3d", "BTS.c3d", "Dance1.c3d"}) {
    auto t = formats::load_recording(test::corpus_dir() / name);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    for (const auto mode : {compress_mode::stream, compress_mode::offline}) {
      SCOPED_TRACE(testing::Message() << name << " mode " << int(mode));
      compress_options o;
      o.config.error_bound_mm = 2.0;
      o.mode = mode;
      auto s = compress_trajectory(*t, o);
      ASSERT_TRUE(s.ok()) << s.err().describe();
      auto d = knot_decoder::create(s->descriptor);
      ASSERT_TRUE(d.ok());
      for (const auto& r : s->records) {
        if (r.type == stream_record::kind::batch) {
          ASSERT_TRUE(d->decode_batch(r.bytes).ok());
        }
      }
      std::size_t valid = 0, runs = 0;
      const hermite_basis_rows rows(64, true);  // longer segments: computed, not looked up
      for (std::size_t c = 0; c < t->marker_count(); ++c) {
        runs += d->runs(c).size();
        run_sampler walk(d->runs(c));
        run_sampler tabled(d->runs(c), &rows);  // the basis looked up: still the same bits
        // From before the first frame to after the last: nothing outside the runs either.
        for (std::int64_t f = -3; f < std::int64_t(t->frames) + 3; ++f) {
          const auto want = d->sample(c, f);
          const auto got = walk.at(f);
          const auto tab = tabled.at(f);
          ASSERT_EQ(want.has_value(), got.has_value()) << "channel " << c << " frame " << f;
          ASSERT_EQ(want.has_value(), tab.has_value()) << "channel " << c << " frame " << f;
          if (!want) continue;
          ++valid;
          ASSERT_TRUE(same_bits(*want, *got)) << "channel " << c << " frame " << f;
          ASSERT_TRUE(same_bits(*want, *tab)) << "channel " << c << " frame " << f;
        }
      }
      EXPECT_GT(valid, t->frames);
      // Walking_Hybrid_2 and BTS have gaps (runs end and start again); Dance1 has none.
      if (std::strcmp(name, "Dance1.c3d") != 0) {
        EXPECT_GT(runs, t->marker_count());
      }
    }
  }
}

// A live client decodes for hours: what discard_before keeps must not grow with the session,
// even for markers never occluded (one run that only grows), and must not change any sample it
// is still asked for.
TEST(RunSampler, DiscardBeforeKeepsALiveDecoderBoundedAndItsSamplesUnchanged) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto one = formats::load_recording(test::corpus_dir() / "Dance1.c3d");  // no gaps
  ASSERT_TRUE(one.ok()) << one.err().describe();
  trajectory t = *one;  // the recording ten times over, frames running on
  const std::size_t n = one->frames * one->marker_count();
  for (int i = 1; i < 10; ++i) {
    t.positions_mm.insert(t.positions_mm.end(), one->positions_mm.begin(), one->positions_mm.begin() + std::ptrdiff_t(n));
    t.valid.insert(t.valid.end(), one->valid.begin(), one->valid.begin() + std::ptrdiff_t(n));
  }
  t.frames = one->frames * 10;
  compress_options o;
  o.config.error_bound_mm = 2.0;
  auto s = compress_trajectory(t, o);
  ASSERT_TRUE(s.ok()) << s.err().describe();
  auto keep_all = knot_decoder::create(s->descriptor);
  auto live = knot_decoder::create(s->descriptor);
  ASSERT_TRUE(keep_all.ok() && live.ok());
  const std::int64_t latency = live->descriptor().max_latency_frames;
  std::vector<std::size_t> most(11, 0);  // knots held, at most, in each pass
  std::int64_t next = 0;
  for (const auto& r : s->records) {
    if (r.type != stream_record::kind::batch) continue;
    ASSERT_TRUE(keep_all->decode_batch(r.bytes).ok());
    ASSERT_TRUE(live->decode_batch(r.bytes).ok());
    // What a live client does: take the frames that are final, then forget what lies before.
    const std::int64_t final_through = live->decoded_through() - latency;
    for (std::size_t c = 0; c < t.marker_count(); ++c) {
      run_sampler walk(live->runs(c));
      for (std::int64_t f = next; f <= final_through; ++f) {
        const auto want = keep_all->sample(c, f);
        const auto got = walk.at(f);
        ASSERT_EQ(want.has_value(), got.has_value()) << "channel " << c << " frame " << f;
        if (want) {
          ASSERT_TRUE(same_bits(*want, *got)) << "channel " << c << " frame " << f;
        }
      }
    }
    next = std::max(next, final_through + 1);
    live->discard_before(next);
    std::size_t knots = 0;
    for (std::size_t c = 0; c < t.marker_count(); ++c) {
      for (const auto& run : live->runs(c)) knots += run.knots.size();
    }
    auto& m = most[std::min<std::size_t>(10, std::size_t(next) / one->frames)];
    m = std::max(m, knots);
  }
  EXPECT_GT(next, std::int64_t(t.frames) - latency - 1);
  // Bounded by the window, not by the session: the last pass holds no more than the second
  // (without the trim every knot of the session stays: ten times as many by the end).
  EXPECT_LE(most[9], most[1] + t.marker_count() / 4) << most[1] << " " << most[9];
  EXPECT_LT(most[9], 8 * t.marker_count());
}
