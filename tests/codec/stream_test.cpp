#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "sample_agreement.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {

// Random smooth-ish trajectories with gaps, NaNs, flagged-invalid samples, jumps and still spells.
trajectory random_trajectory(unsigned seed, std::size_t frames, std::size_t markers, double scale) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  trajectory t;
  t.rate_hz = 100;
  for (std::size_t m = 0; m < markers; ++m) t.labels.push_back("m" + std::to_string(m));
  t.resize(frames);
  for (std::size_t m = 0; m < markers; ++m) {
    vec3 p{u(g) * scale, u(g) * scale, u(g) * scale}, v{};
    for (std::size_t f = 0; f < frames; ++f) {
      const double r = u(g);
      if (r > 0.97) v = vec3{u(g), u(g), u(g)};          // change of motion
      if (r < -0.995) p = p + 50.0 * vec3{u(g), u(g), u(g)};  // jump
      if (m % 3 != 0) p = p + v + 0.2 * vec3{u(g), u(g), u(g)};  // marker 0, 3, ... stand still
      const std::size_t i = t.index(f, m);
      t.positions_mm[i] = p;
      t.valid[i] = 1;
      if (std::fabs(u(g)) > 0.97) t.valid[i] = 0;
      if (u(g) > 0.99) t.positions_mm[i].y = std::numeric_limits<double>::quiet_NaN();
      if (u(g) > 0.995) t.positions_mm[i].z = std::numeric_limits<double>::infinity();
    }
  }
  return t;
}

encoded_stream encode(const trajectory& t, double bound, std::int64_t latency_us, std::uint32_t sync = 0,
                      std::uint8_t version = k_codec_version) {
  compress_options o;
  o.config.error_bound_mm = bound;
  o.config.codec_version = version;
  o.config.max_latency = std::chrono::microseconds(latency_us);
  o.sync_interval_frames = sync;
  auto s = compress_trajectory(t, o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.err().describe());
  return std::move(*s);
}

void expect_bound(const trajectory& t, const encoded_stream& s, double bound) {
  auto d = decompress_stream(s, t.frames, t.labels);
  ASSERT_TRUE(d.ok()) << d.err().describe();
  const auto e = compare(t, *d, bound);
  EXPECT_EQ(e.violations, 0u);
  EXPECT_EQ(e.validity_mismatches, 0u);
  EXPECT_LE(e.max_mm, bound);
  EXPECT_EQ(s.stats.max_error_mm, e.max_mm);  // the encoder's proof used the decoder's arithmetic
}

}  // namespace

TEST(Stream, RandomTrajectoriesMeetTheBoundAtEveryLatency) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const auto t = random_trajectory(seed, 400, 5, 1000);
    for (double bound : {0.01, 1.0, 10.0, 500.0})
      for (std::int64_t lat : {0, 10'000, 20'000, 100'000, 1'000'000}) {
        SCOPED_TRACE(testing::Message() << "seed " << seed << " bound " << bound << " latency " << lat);
        expect_bound(t, encode(t, bound, lat), bound);
      }
  }
}

TEST(Stream, HugeCoordinatesAndTinyBounds) {
  auto t = random_trajectory(9, 200, 3, 1e7);  // ten kilometres away
  expect_bound(t, encode(t, 1e-3, 100'000), 1e-3);
  expect_bound(t, encode(t, 1e5, 50'000), 1e5);
  const auto near = random_trajectory(10, 200, 3, 1e3);
  expect_bound(near, encode(near, 1e-6, 50'000), 1e-6);  // the smallest bound a descriptor allows
  // Far beyond the grid's range: treated as missing (counted), never propagated.
  t.positions_mm[t.index(10, 1)] = {1e300, 0, 0};
  t.valid[t.index(10, 1)] = 1;
  auto s = encode(t, 1e-3, 100'000);
  EXPECT_EQ(s.stats.out_of_range, 1u);
  auto d = decompress_stream(s, t.frames, t.labels);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->valid[d->index(10, 1)], 0);
}

TEST(Stream, DeterministicAndFrameOverloadGivesSameBytes) {
  const auto t = random_trajectory(3, 300, 4, 800);
  const auto a = encode(t, 2.0, 100'000);
  const auto b = encode(t, 2.0, 100'000);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (std::size_t i = 0; i < a.records.size(); ++i) EXPECT_EQ(a.records[i].bytes, b.records[i].bytes);
  // Same frames through push(const frame&).
  encoder_config cfg;
  cfg.error_bound_mm = 2.0;
  cfg.rate_hz = t.rate_hz;
  cfg.channel_count = 4;
  cfg.first_frame_number = t.first_frame;
  auto enc = stream_encoder::create(cfg);
  ASSERT_TRUE(enc.ok());
  EXPECT_EQ(serialize(enc->descriptor()), a.descriptor);
  std::vector<batch> out;
  for (std::size_t f = 0; f < t.frames; ++f) {
    frame fr;
    fr.counter = f;
    for (std::size_t m = 0; m < 4; ++m) {
      fr.positions_mm.push_back(t.at(f, m));
      fr.status.push_back(t.is_valid(f, m) ? marker_status::visible : marker_status::occluded);
    }
    ASSERT_TRUE(enc->push(fr, out).ok());
  }
  enc->finish(out);
  ASSERT_EQ(out.size(), a.records.size());
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].payload, a.records[i].bytes) << i;
}

TEST(Stream, LatencyBoundHoldsForEveryKnotAndGapsAreExact) {
  const auto t = random_trajectory(5, 500, 6, 500);
  for (std::int64_t lat_us : {10'000, 50'000, 100'000}) {
    const std::int64_t L = lat_us / 10'000;  // 100 Hz
    compress_options o;
    o.config.error_bound_mm = 1.0;
    o.config.max_latency = std::chrono::microseconds(lat_us);
    o.config.rate_hz = 100;
    o.config.channel_count = 6;
    auto enc = stream_encoder::create(o.config);
    ASSERT_TRUE(enc.ok());
    auto dec = knot_decoder::create(serialize(enc->descriptor()));
    ASSERT_TRUE(dec.ok());
    std::vector<batch> out;
    std::vector<std::uint8_t> valid(6);
    std::vector<std::vector<std::uint8_t>> in_gap(6, std::vector<std::uint8_t>(t.frames, 0));
    auto check = [&](const batch& b) {
      ASSERT_TRUE(dec->decode_batch(b.payload).ok());
      for (const auto& gp : b.gaps)
        for (auto f = gp.first; f <= gp.last; ++f) in_gap[gp.channel][std::size_t(f)] = 1;
      // Every sample older than the latency bound is final now.
      for (std::size_t m = 0; m < 6; ++m) {
        for (std::int64_t f = 0; f <= b.last_frame - L; ++f) {
          const std::size_t i = t.index(std::size_t(f), m);
          const bool v = t.valid[i] && t.positions_mm[i].finite();
          if (v) {
            EXPECT_GE(dec->covered_through(m), f);
            const auto r = dec->sample(m, f);
            ASSERT_TRUE(r.has_value()) << "frame " << f << " marker " << m << " at " << b.last_frame;
            EXPECT_LE(distance(*r, t.positions_mm[i]), 1.0);
          }
        }
      }
    };
    for (std::size_t f = 0; f < t.frames; ++f) {
      for (std::size_t m = 0; m < 6; ++m) valid[m] = t.valid[t.index(f, m)];
      ASSERT_TRUE(enc->push(std::int64_t(f), std::span(t.positions_mm).subspan(f * 6, 6), valid, out).ok());
      for (const auto& b : out) check(b);
      out.clear();
    }
    enc->finish(out);
    for (const auto& b : out) check(b);
    EXPECT_LE(enc->stats().max_latency_frames, std::uint32_t(L));
    for (std::size_t m = 0; m < 6; ++m)
      for (std::size_t f = 0; f < t.frames; ++f) {
        const std::size_t i = t.index(f, m);
        const bool v = t.valid[i] && t.positions_mm[i].finite();
        EXPECT_EQ(in_gap[m][f] != 0, !v) << "gap report, frame " << f << " marker " << m;
        EXPECT_EQ(dec->sample(m, std::int64_t(f)).has_value(), v);
      }
  }
}

TEST(Stream, RestartFromAnySyncPointGivesTheSameSamples) {
  const auto t = random_trajectory(11, 600, 5, 700);
  for (const std::uint8_t version : {k_codec_oldest_version, k_codec_version}) {
    SCOPED_TRACE(testing::Message() << "codec version " << int(version));
    const auto s = encode(t, 0.5, 100'000, 37, version);
    auto full = knot_decoder::create(s.descriptor);
    ASSERT_TRUE(full.ok());
    for (const auto& r : s.records)
      if (r.type == stream_record::kind::batch) {
        ASSERT_TRUE(full->decode_batch(r.bytes).ok());
      }
    std::size_t syncs = 0;
    for (std::size_t i = 0; i < s.records.size(); ++i) {
      if (s.records[i].type != stream_record::kind::sync) continue;
      ++syncs;
      auto late = knot_decoder::create(s.descriptor);
      ASSERT_TRUE(late.ok());
      ASSERT_TRUE(late->apply_sync(s.records[i].bytes).ok());
      for (std::size_t j = i + 1; j < s.records.size(); ++j)
        if (s.records[j].type == stream_record::kind::batch) {
          ASSERT_TRUE(late->decode_batch(s.records[j].bytes).ok());
        }
      for (std::size_t m = 0; m < 5; ++m)
        for (std::int64_t f = s.records[i].last_frame + 1; f < std::int64_t(t.frames); ++f) {
          const auto a = full->sample(m, f), b = late->sample(m, f);
          ASSERT_EQ(a.has_value(), b.has_value()) << f;
          if (a) {
            EXPECT_EQ(*a, *b);
          }
        }
    }
    EXPECT_GT(syncs, 10u);
  }
}

// A sync point carries its stream's layout version; one from a stream of another version is
// refused, not decoded with the wrong grammar.
TEST(Stream, SyncPointOfAnotherVersionIsRefused) {
  const auto t = random_trajectory(12, 200, 3, 200);
  const auto v1 = encode(t, 0.5, 100'000, 50, k_codec_oldest_version);
  const auto v2 = encode(t, 0.5, 100'000, 50, k_codec_version);
  const auto sync_of = [](const encoded_stream& s) {
    for (const auto& r : s.records)
      if (r.type == stream_record::kind::sync) return r.bytes;
    return std::vector<std::uint8_t>{};
  };
  ASSERT_FALSE(sync_of(v1).empty());
  auto d1 = knot_decoder::create(v1.descriptor);
  auto d2 = knot_decoder::create(v2.descriptor);
  ASSERT_TRUE(d1.ok() && d2.ok());
  EXPECT_EQ(d1->descriptor().version, k_codec_oldest_version);
  EXPECT_TRUE(d1->apply_sync(sync_of(v1)).ok());
  EXPECT_FALSE(d1->apply_sync(sync_of(v2)).ok());
  EXPECT_FALSE(d2->apply_sync(sync_of(v1)).ok());
  EXPECT_TRUE(d2->apply_sync(sync_of(v2)).ok());
}

TEST(Stream, ResamplesContinuouslyBetweenFrames) {
  trajectory t;
  t.rate_hz = 100;
  t.labels = {"a"};
  t.resize(100);
  for (std::size_t f = 0; f < 100; ++f) {
    t.positions_mm[f] = {100 * std::sin(double(f) * 0.05), 0, 0};
    t.valid[f] = 1;
  }
  const auto s = encode(t, 0.5, 100'000);
  auto dec = knot_decoder::create(s.descriptor);
  ASSERT_TRUE(dec.ok());
  for (const auto& r : s.records) ASSERT_TRUE(dec->decode_batch(r.bytes).ok());
  for (double ft = 0; ft <= 99; ft += 0.25) {
    const auto p = dec->evaluate(0, ft);
    ASSERT_TRUE(p.has_value()) << ft;
    EXPECT_NEAR(p->x, 100 * std::sin(ft * 0.05), 1.0) << ft;
  }
  EXPECT_FALSE(dec->evaluate(0, 99.5).has_value());
}

// Garbage where a sync point or a batch belongs, fed to a decoder half-way through a real stream:
// random bytes, and real sync points cut short or with a byte appended. A sync point is checked
// whole before it changes anything, so each of those is refused and leaves every sample as it was.
// A batch carries no check of its own (the record's CRC guards it on the wire) and random bytes
// may decode; a refused one never moves decoded_through(). Either way the decoder stays usable:
// the next real sync point and the batches after it decode to the end of the stream.
TEST(Stream, DecoderRefusesGarbageAndRecoversAtTheNextSyncPoint) {
  const auto t = random_trajectory(13, 300, 5, 500);
  const auto s = encode(t, 0.5, 100'000, 40);
  std::vector<std::size_t> syncs;
  for (std::size_t i = 0; i < s.records.size(); ++i)
    if (s.records[i].type == stream_record::kind::sync) syncs.push_back(i);
  ASSERT_GE(syncs.size(), 3u);
  const std::size_t cut = syncs[syncs.size() / 2];  // garbage arrives just before this sync point
  const std::vector<std::uint8_t>& real_sync = s.records[cut].bytes;

  // Every sample of every channel the decoder holds up to `through` (nullopt where it has none).
  const auto samples_of = [&](const knot_decoder& d) {
    std::vector<std::optional<vec3>> out;
    for (std::size_t m = 0; m < t.marker_count(); ++m)
      for (std::int64_t f = 0; f <= d.decoded_through(); ++f) out.push_back(d.sample(m, f));
    return out;
  };
  std::mt19937 g(1);
  std::vector<std::vector<std::uint8_t>> garbage;
  for (int i = 0; i < 400; ++i) {
    std::vector<std::uint8_t> junk(std::size_t(g() % 64));
    for (auto& b : junk) b = std::uint8_t(g());
    garbage.push_back(std::move(junk));
  }
  for (std::size_t n = 0; n < real_sync.size(); ++n) garbage.emplace_back(real_sync.begin(), real_sync.begin() + std::ptrdiff_t(n));
  for (std::uint8_t extra : {0x00, 0x01, 0x7f, 0xff}) {
    garbage.push_back(real_sync);
    garbage.back().push_back(extra);
  }

  std::size_t batches_accepted = 0;
  for (const auto& junk : garbage) {
    auto dec = knot_decoder::create(s.descriptor);
    ASSERT_TRUE(dec.ok());
    for (std::size_t i = 0; i < cut; ++i)
      if (s.records[i].type == stream_record::kind::batch) {
        ASSERT_TRUE(dec->decode_batch(s.records[i].bytes).ok());
      }
    const auto through = dec->decoded_through();
    const auto before = samples_of(*dec);
    ASSERT_FALSE(dec->apply_sync(junk).ok()) << junk.size() << " bytes of garbage taken as a sync point";
    ASSERT_EQ(dec->decoded_through(), through);
    ASSERT_TRUE(samples_of(*dec) == before) << "a refused sync point changed the samples";
    const bool accepted = dec->decode_batch(junk).ok();
    batches_accepted += accepted;
    if (!accepted) {
      ASSERT_EQ(dec->decoded_through(), through) << "a refused batch moved decoded_through()";
    }
    ASSERT_TRUE(dec->apply_sync(real_sync).ok());
    for (std::size_t i = cut + 1; i < s.records.size(); ++i)
      if (s.records[i].type == stream_record::kind::batch) {
        ASSERT_TRUE(dec->decode_batch(s.records[i].bytes).ok()) << "record " << i << " after the garbage";
      }
    // To the stream's last frame (beyond it only when garbage decoded as a batch of later frames).
    if (accepted) {
      ASSERT_GE(dec->decoded_through(), std::int64_t(t.frames) - 1);
    } else {
      ASSERT_EQ(dec->decoded_through(), std::int64_t(t.frames) - 1);
    }
  }
  std::printf("garbage: %zu inputs, every one refused as a sync point; %zu decoded as a batch\n", garbage.size(),
              batches_accepted);
  // Mostly refused: random bytes rarely make a well-formed batch header and events.
  EXPECT_LT(batches_accepted, garbage.size() / 2);
}

TEST(Stream, SkippedFrameIndicesDecodeAsMissing) {
  const auto t = random_trajectory(21, 200, 3, 400);
  encoder_config cfg;
  cfg.error_bound_mm = 1.0;
  cfg.rate_hz = 100;
  cfg.channel_count = 3;
  auto enc = stream_encoder::create(cfg);
  ASSERT_TRUE(enc.ok());
  auto dec = knot_decoder::create(serialize(enc->descriptor()));
  ASSERT_TRUE(dec.ok());
  std::vector<batch> out;
  std::vector<std::uint8_t> valid(3);
  auto pushed = [](std::size_t f) { return f < 57 || f >= 93; };  // frames 57..92 never arrive
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (!pushed(f)) continue;
    for (std::size_t m = 0; m < 3; ++m) valid[m] = t.valid[t.index(f, m)];
    ASSERT_TRUE(enc->push(std::int64_t(f), std::span(t.positions_mm).subspan(f * 3, 3), valid, out).ok());
  }
  enc->finish(out);
  EXPECT_FALSE(enc->push(5, std::span(t.positions_mm).subspan(0, 3), valid, out).ok());  // not increasing
  for (const auto& b : out) ASSERT_TRUE(dec->decode_batch(b.payload).ok());
  for (std::size_t m = 0; m < 3; ++m)
    for (std::size_t f = 0; f < t.frames; ++f) {
      const std::size_t i = t.index(f, m);
      const bool v = pushed(f) && t.valid[i] && t.positions_mm[i].finite();
      const auto r = dec->sample(m, std::int64_t(f));
      ASSERT_EQ(r.has_value(), v) << f;
      if (v) {
        EXPECT_LE(distance(*r, t.positions_mm[i]), 1.0);
      }
    }
}

// decompress_stream walks segment by segment from a basis table (SSE2 where there is one): every
// sample must be the decoder's own sample() bit for bit, present exactly where sample() has one.
TEST(Stream, DecompressStreamIsTheDecodersSampleBitForBit) {
  for (unsigned seed = 11; seed <= 13; ++seed) {
    const auto t = random_trajectory(seed, 700, 6, 900);
    for (double bound : {0.05, 2.0, 40.0}) {
      SCOPED_TRACE(testing::Message() << "seed " << seed << " bound " << bound);
      const auto s = encode(t, bound, 100'000);
      const auto r = test::compare_decompress_with_sample(s, t.frames);
      EXPECT_GT(r.present, t.frames * t.marker_count() / 2);
      EXPECT_EQ(r.validity, 0u);
      EXPECT_EQ(r.differ, 0u);
    }
  }
}
