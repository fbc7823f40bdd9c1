// run_sampler gives, bit for bit, what stream_decoder::sample gives, on real recordings, for the
// live codec (with gaps: runs that end and start again) and the offline (natural spline) kind.
#include <gtest/gtest.h>

#include <cstring>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/run_sampler.hpp"
#include "knotstream/codec/stream_decoder.hpp"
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
      auto d = stream_decoder::create(s->descriptor);
      ASSERT_TRUE(d.ok());
      for (const auto& r : s->records) {
        if (r.type == stream_record::kind::batch) {
          ASSERT_TRUE(d->decode_batch(r.bytes).ok());
        }
      }
      std::size_t valid = 0, runs = 0;
      for (std::size_t c = 0; c < t->marker_count(); ++c) {
        runs += d->runs(c).size();
        run_sampler walk(d->runs(c));
        // From before the first frame to after the last: nothing outside the runs either.
        for (std::int64_t f = -3; f < std::int64_t(t->frames) + 3; ++f) {
          const auto want = d->sample(c, f);
          const auto got = walk.at(f);
          ASSERT_EQ(want.has_value(), got.has_value()) << "channel " << c << " frame " << f;
          if (!want) continue;
          ++valid;
          ASSERT_TRUE(same_bits(*want, *got)) << "channel " << c << " frame " << f;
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
