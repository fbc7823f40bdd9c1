// The codec regression run over the real recordings (as ACL does it): asserts the error bound
// sample by sample at every bound and latency, and prints the byte ratio.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/offline.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/test/corpus.hpp"
#include "reference_greedy.hpp"
#include "sample_agreement.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {
// The 22 distinct recordings: every .c3d, one of the six Eb015* encodings.
std::vector<std::filesystem::path> distinct_recordings() {
  std::vector<std::filesystem::path> out;
  for (const auto& p : test::corpus_files(".c3d")) {
    const auto n = p.filename().string();
    if (n.rfind("Eb015", 0) == 0 && n != "Eb015pr.c3d") continue;
    out.push_back(p);
  }
  return out;
}
}  // namespace

TEST(CodecCorpus, ErrorBoundHoldsOnEveryRecordingBoundAndLatency) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto files = distinct_recordings();
  ASSERT_EQ(files.size(), 22u);
  for (const double cm : {0.1, 0.5, 1.0, 2.0}) {
    double raw = 0, bytes = 0, bytes_500 = 0;
    for (const auto& path : files) {
      auto t = formats::load_recording(path);
      ASSERT_TRUE(t.ok()) << t.err().describe();
      const std::int64_t one_frame_us = std::int64_t(std::ceil(1e6 / t->rate_hz));
      for (const std::int64_t lat :
           {one_frame_us, std::int64_t(20'000), std::int64_t(100'000), std::int64_t(500'000)}) {
        SCOPED_TRACE(testing::Message() << path.filename() << " " << cm << " cm, latency " << lat << " us");
        compress_options o;
        o.config.error_bound_mm = cm * 10;
        o.config.max_latency = std::chrono::microseconds(lat);
        auto s = compress_trajectory(*t, o);
        ASSERT_TRUE(s.ok()) << s.err().describe();
        auto d = decompress_stream(*s, t->frames, t->labels);
        ASSERT_TRUE(d.ok()) << d.err().describe();
        const auto e = compare(*t, *d, cm * 10);
        EXPECT_EQ(e.violations, 0u);
        EXPECT_EQ(e.validity_mismatches, 0u);
        // The encoder's own account of its error is the decoder's, bit for bit.
        EXPECT_EQ(s->stats.max_error_mm, e.max_mm);
        EXPECT_LE(s->stats.max_latency_frames, s->records.empty() ? 0u : std::uint32_t(double(lat) * t->rate_hz / 1e6 + 1e-9));
        if (lat == 100'000) {
          raw += double(t->frames * t->marker_count() * 12);
          bytes += double(encoded_bytes(*s));
        }
        if (lat == 500'000) bytes_500 += double(encoded_bytes(*s));
      }
    }
    std::printf("[ codec ] %.1f cm: aggregate byte ratio %.2fx at 100 ms, %.2fx at 500 ms\n", cm, raw / bytes,
                raw / bytes_500);
    // A longer window must not cost bytes (the tangent fit and grid once grew with it: 500 ms was
    // 15 % below 100 ms at 0.5 cm). At 0.1 cm it still does, by 4-6 % (docs/resampling.md).
    if (cm >= 0.5) {
      EXPECT_LE(bytes_500, bytes) << cm << " cm";
    }
  }
}

// Version 1 streams are still written byte for byte as the version 1 encoder wrote them (FNV-1a
// of descriptor, batches and sync points, from the encoder at commit c09ab22, the last to write
// version 1 by default), and still decode within the bound: recordings made then decode now.
TEST(CodecCorpus, Version1StreamsAreTheFirstLayoutByteForByte) {
  KNOTSTREAM_REQUIRE_CORPUS();
  struct golden {
    const char* file;
    double mm;
    std::uint64_t fnv;
  };
  const golden cases[] = {
      {"Walk1.c3d", 1.0, 0x0a5256c25f948685ull},  {"Walk1.c3d", 5.0, 0x01b6c3e9ee5b96d0ull},
      {"Walk1.c3d", 20.0, 0x7e739db822af29a2ull}, {"RCH.08.c3d", 1.0, 0x3146e7813218d0a4ull},
      {"RCH.08.c3d", 5.0, 0x8d2283e4ae762342ull}, {"RCH.08.c3d", 20.0, 0x74a35d2c569daf79ull},
  };
  for (const auto& g : cases) {
    SCOPED_TRACE(testing::Message() << g.file << " " << g.mm << " mm");
    auto t = formats::load_recording(test::corpus_dir() / g.file);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    std::size_t bytes[2] = {0, 0};
    for (const std::uint8_t version : {std::uint8_t(1), k_codec_version}) {
      compress_options o;
      o.config.error_bound_mm = g.mm;
      o.config.codec_version = version;
      o.sync_interval_frames = 50;
      auto s = compress_trajectory(*t, o);
      ASSERT_TRUE(s.ok()) << s.err().describe();
      std::uint64_t h = 1469598103934665603ull;
      auto fnv = [&](const std::vector<std::uint8_t>& b) {
        for (auto x : b) h = (h ^ x) * 1099511628211ull;
      };
      fnv(s->descriptor);
      for (const auto& r : s->records) fnv(r.bytes);
      if (version == 1) {
        EXPECT_EQ(h, g.fnv) << std::hex << h;
      }
      bytes[version == 1 ? 0 : 1] = encoded_bytes(*s);
      auto d = decompress_stream(*s, t->frames, t->labels);
      ASSERT_TRUE(d.ok()) << d.err().describe();
      const auto e = compare(*t, *d, g.mm);
      EXPECT_EQ(e.violations, 0u);
      EXPECT_EQ(e.validity_mismatches, 0u);
    }
    EXPECT_LT(bytes[1], bytes[0]) << "version 2 is smaller";
  }
}

TEST(CodecCorpus, OfflineGreedyMeetsTheBound) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const auto& path : distinct_recordings()) {
    auto t = formats::load_recording(path);
    ASSERT_TRUE(t.ok());
    const auto r = resample_offline(*t, 5.0);
    EXPECT_LE(r.max_error_mm, 5.0) << path;
    const auto rec = reconstruct_offline(*t, r);
    const auto e = compare(*t, rec, 5.0);
    EXPECT_EQ(e.violations, 0u) << path;
    EXPECT_EQ(e.validity_mismatches, 0u) << path;
  }
}

TEST(CodecCorpus, OfflineAndSyncFileFormatsMeetTheBoundOnEveryRecording) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto files = distinct_recordings();
  std::vector<trajectory> ts;
  for (const auto& path : files) {
    auto t = formats::load_recording(path);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    ts.push_back(std::move(*t));
  }
  for (const auto mode : {compress_mode::offline, compress_mode::sync}) {
    for (const double cm : {0.1, 0.5, 1.0, 2.0}) {
      double raw = 0, bytes = 0;
      for (std::size_t i = 0; i < ts.size(); ++i) {
        SCOPED_TRACE(testing::Message() << files[i].filename() << " " << cm << " cm, mode " << int(mode));
        compress_options o;
        o.config.error_bound_mm = cm * 10;
        o.mode = mode;
        auto s = compress_trajectory(ts[i], o);
        ASSERT_TRUE(s.ok()) << s.err().describe();
        auto d = decompress_stream(*s, ts[i].frames, ts[i].labels);
        ASSERT_TRUE(d.ok()) << d.err().describe();
        const auto e = compare(ts[i], *d, cm * 10);
        EXPECT_EQ(e.violations, 0u);
        EXPECT_EQ(e.validity_mismatches, 0u);
        EXPECT_EQ(s->stats.max_error_mm, e.max_mm);
        raw += double(ts[i].frames * ts[i].marker_count() * 12);
        bytes += double(encoded_bytes(*s));
      }
      std::printf("[ codec ] %s file format, %.1f cm: aggregate byte ratio %.2fx\n",
                  mode == compress_mode::offline ? "offline" : "sync", cm, raw / bytes);
    }
  }
}

TEST(CodecCorpus, OfflineKnotChoiceOnASmallRealTrajectoryMatchesTheReferences) {
  KNOTSTREAM_REQUIRE_CORPUS();
  // Marker 0 ("THEA") of Sample_Jump2.c3d (Motion Analysis Cortex, 120 Hz), frames 0..39, at
  // ErrLim = 0.1 cm. Hand check (plain Python floats, the natural spline solved by elimination,
  // independent of both implementations), the greedy step by step:
  //  1. knots {0, 39}: two knots make the natural spline the chord, y0 + f/39 (y39 - y0). The
  //     sample farthest from it is frame 16 at 93.81 mm (15: 93.61, 17: 93.25): insert 16.
  //  2. {0, 16, 39}: one interior moment, M1 = 6((y39-y16)/23 - (y16-y0)/16) / (2·39). Worst:
  //     frame 31 at 26.26 mm (30: 26.25): insert 31.
  //  3. {0, 16, 31, 39}: worst frame 7 at 6.72 mm (6: 6.62): insert 7.
  //  4. {0, 7, 16, 31, 39}: worst frame 36 at 4.21 mm (35: 4.05): insert 36.
  //  5. {0, 7, 16, 31, 36, 39}: worst frame 23 at 1.27 mm (24: 1.25): insert 23.
  //  6. {0, 7, 16, 23, 31, 36, 39}: worst frame 38 at 0.545 mm <= 1 mm: stop, 7 knots.
  const auto path = test::corpus_dir() / "Sample_Jump2.c3d";
  auto t = formats::load_recording(path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  ASSERT_EQ(t->labels[0], "THEA");
  std::vector<vec3> s;
  for (std::size_t f = 0; f < 40; ++f) {
    ASSERT_TRUE(t->is_valid(f, 0));
    s.push_back(t->at(f, 0));
  }
  const std::vector<std::int64_t> hand_checked{0, 7, 16, 23, 31, 36, 39};
  std::vector<std::pair<std::int64_t, double>> steps;
  EXPECT_EQ(test::dense_reference_greedy(s, 1.0, &steps), hand_checked);
  EXPECT_EQ(resample_run(s, 1.0), hand_checked);
  const std::vector<std::pair<std::int64_t, double>> expected{{16, 93.8101}, {31, 26.2578}, {7, 6.7228},
                                                              {36, 4.2108},  {23, 1.2654},  {38, 0.5448}};
  ASSERT_EQ(steps.size(), expected.size());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    EXPECT_EQ(steps[i].first, expected[i].first) << "step " << i + 1;
    EXPECT_NEAR(steps[i].second, expected[i].second, 1e-4) << "step " << i + 1;
  }
  // The same stretch at other bounds: the fast greedy equals the naive one.
  for (const double bound : {0.2, 0.5, 2.0, 5.0}) EXPECT_EQ(resample_run(s, bound), test::dense_reference_greedy(s, bound)) << bound;
}

// decompress_stream (segment walk, SSE2 x/y) and knot_decoder::sample (search per sample) are
// the same reconstruction, bit for bit, on every real recording.
TEST(CodecCorpus, DecompressStreamIsTheDecodersSampleBitForBit) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const auto& path : distinct_recordings()) {
    SCOPED_TRACE(path.filename());
    auto t = formats::load_recording(path);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    compress_options o;
    o.config.error_bound_mm = 1.0;
    auto s = compress_trajectory(*t, o);
    ASSERT_TRUE(s.ok()) << s.err().describe();
    const auto r = test::compare_decompress_with_sample(*s, t->frames);
    EXPECT_GT(r.present, 0u);
    EXPECT_EQ(r.validity, 0u);
    EXPECT_EQ(r.differ, 0u);
  }
}
