// The offline file formats (spline kinds natural_cubic_offline / natural_cubic_sync): the paper's
// greedy and the sync baseline with knot values on a grid, decoded by knot_decoder.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/offline.hpp"
#include "knotstream/codec/knot_decoder.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {

// Smooth random motion with gaps, NaNs, flagged-invalid samples and still markers.
trajectory random_trajectory(unsigned seed, std::size_t frames, std::size_t markers) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  trajectory t;
  t.rate_hz = 100;
  for (std::size_t m = 0; m < markers; ++m) t.labels.push_back("m" + std::to_string(m));
  t.resize(frames);
  for (std::size_t m = 0; m < markers; ++m) {
    vec3 p{u(g) * 500, u(g) * 500, u(g) * 500}, v{};
    for (std::size_t f = 0; f < frames; ++f) {
      if (u(g) > 0.95) v = vec3{u(g), u(g), u(g)};
      if (m % 3 != 0) p = p + v + 0.1 * vec3{u(g), u(g), u(g)};
      const std::size_t i = t.index(f, m);
      t.positions_mm[i] = p;
      t.valid[i] = std::fabs(u(g)) > 0.98 ? 0 : 1;
      if (u(g) > 0.995) t.positions_mm[i].x = std::numeric_limits<double>::quiet_NaN();
    }
  }
  return t;
}

encoded_stream encode(const trajectory& t, double bound, compress_mode mode) {
  compress_options o;
  o.config.error_bound_mm = bound;
  o.mode = mode;
  auto s = compress_trajectory(t, o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.err().describe());
  return std::move(*s);
}

}  // namespace

TEST(NaturalCodec, RoundTripMeetsTheBoundWithQuantisationIncluded) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const auto t = random_trajectory(seed, 500, 6);
    for (const auto mode : {compress_mode::offline, compress_mode::sync}) {
      for (const double bound : {0.01, 1.0, 20.0}) {
        SCOPED_TRACE(testing::Message() << "seed " << seed << " mode " << int(mode) << " bound " << bound);
        const auto s = encode(t, bound, mode);
        auto desc = parse_descriptor(s.descriptor);
        ASSERT_TRUE(desc.ok());
        EXPECT_EQ(desc->kind, mode == compress_mode::offline ? spline_kind::natural_cubic_offline
                                                             : spline_kind::natural_cubic_sync);
        auto d = decompress_stream(s, t.frames, t.labels);
        ASSERT_TRUE(d.ok()) << d.err().describe();
        const auto e = compare(t, *d, bound);
        EXPECT_EQ(e.violations, 0u);
        EXPECT_EQ(e.validity_mismatches, 0u);
        EXPECT_GT(e.samples, 2000u);
        EXPECT_LE(e.max_mm, bound);
        EXPECT_EQ(s.stats.max_error_mm, e.max_mm);  // the encoder's proof is the decoder's arithmetic
        // The knots are those of the greedy on the grid: the same count, and the same frames.
        const double step = desc->position_step_mm;
        if (mode == compress_mode::offline) {
          const auto r = resample_offline(t, bound, step);
          EXPECT_EQ(s.stats.knots, r.total_knots);
          auto dec = knot_decoder::create(s.descriptor);
          ASSERT_TRUE(dec.ok());
          for (const auto& rec : s.records) ASSERT_TRUE(dec->decode_batch(rec.bytes).ok());
          std::size_t i = 0;
          for (std::size_t c = 0; c < t.marker_count(); ++c)
            for (const auto& run : dec->runs(c)) {
              ASSERT_LT(i, r.runs.size());
              ASSERT_EQ(r.runs[i].channel, c);
              ASSERT_EQ(run.knots.size(), r.runs[i].knot_frames.size());
              for (std::size_t k = 0; k < run.knots.size(); ++k) EXPECT_EQ(run.knots[k].frame, r.runs[i].knot_frames[k]);
              ++i;
            }
          EXPECT_EQ(i, r.runs.size());
        } else {
          EXPECT_EQ(s.stats.knots, resample_sync(t, bound, step).total_knots);
        }
      }
    }
  }
}

TEST(NaturalCodec, DeterministicBytes) {
  const auto t = random_trajectory(8, 300, 4);
  for (const auto mode : {compress_mode::offline, compress_mode::sync}) {
    const auto a = encode(t, 2.0, mode), b = encode(t, 2.0, mode);
    EXPECT_EQ(a.descriptor, b.descriptor);
    ASSERT_EQ(a.records.size(), b.records.size());
    for (std::size_t i = 0; i < a.records.size(); ++i) EXPECT_EQ(a.records[i].bytes, b.records[i].bytes);
  }
}

TEST(NaturalCodec, FramesAreFinalOnlyOnceEveryChannelIsDecoded) {
  const auto t = random_trajectory(4, 200, 3);
  const auto s = encode(t, 1.0, compress_mode::offline);
  ASSERT_EQ(s.records.size(), 1u);
  auto dec = knot_decoder::create(s.descriptor);
  ASSERT_TRUE(dec.ok());
  EXPECT_EQ(dec->decoded_through(), -1);
  EXPECT_FALSE(dec->apply_sync(std::vector<std::uint8_t>{1, 0, 3}).ok());  // no sync points
  ASSERT_TRUE(dec->decode_batch(s.records[0].bytes).ok());
  EXPECT_EQ(dec->decoded_through(), std::int64_t(t.frames) - 1);
  EXPECT_FALSE(dec->decode_batch(s.records[0].bytes).ok());  // every channel is in already
  // The curve is continuous: evaluate between frames inside a run.
  const auto& run = dec->runs(1).front();
  if (run.knots.size() > 1) {
    const double t0 = double(run.knots.front().frame) + 0.5;
    EXPECT_TRUE(dec->evaluate(1, t0).has_value());
  }
}

TEST(NaturalCodec, DescriptorKindsAndTheirFixedFields) {
  codec_descriptor d;
  d.kind = spline_kind::natural_cubic_sync;
  d.error_bound_mm = 2;
  d.position_step_mm = 2.2;
  d.rate_hz = 100;
  d.channel_count = 3;
  d.max_latency_frames = 0;
  d.batch_frames = 1;
  d.tangent_divisor = 1;
  const auto bytes = serialize(d);
  EXPECT_EQ(bytes[5], 3);
  auto p = parse_descriptor(bytes);
  ASSERT_TRUE(p.ok()) << p.err().describe();
  EXPECT_EQ(p->kind, spline_kind::natural_cubic_sync);
  d.max_latency_frames = 10;  // offline kinds have no latency bound
  EXPECT_FALSE(validate(d).ok());
  auto bad = bytes;
  bad[5] = 4;
  EXPECT_FALSE(parse_descriptor(bad).ok());
}

TEST(NaturalCodec, DecoderRejectsGarbageWithoutCrashing) {
  const auto t = random_trajectory(6, 120, 4);
  for (const auto mode : {compress_mode::offline, compress_mode::sync}) {
    const auto s = encode(t, 1.0, mode);
    std::mt19937 g(3);
    for (int i = 0; i < 3000; ++i) {
      auto dec = knot_decoder::create(s.descriptor);
      ASSERT_TRUE(dec.ok());
      std::vector<std::uint8_t> junk = s.records[0].bytes;
      if (i % 2) {
        junk.resize(std::size_t(g() % 64));
        for (auto& b : junk) b = std::uint8_t(g());
      } else {
        for (int k = 0; k < 3; ++k) junk[g() % junk.size()] ^= std::uint8_t(1u << (g() % 8));
      }
      (void)dec->decode_batch(junk);
      if (dec->decoded_through() >= 0) {
        for (std::size_t c = 0; c < 4; ++c) (void)dec->sample(c, 5);
      }
    }
  }
}
