// The codec regression run over the real recordings (as ACL does it): asserts the error bound
// sample by sample at every bound and latency, and prints the byte ratio.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/offline.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/test/corpus.hpp"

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
    double raw = 0, bytes = 0;
    for (const auto& path : files) {
      auto t = formats::load_recording(path);
      ASSERT_TRUE(t.ok()) << t.err().describe();
      const std::int64_t one_frame_us = std::int64_t(std::ceil(1e6 / t->rate_hz));
      for (const std::int64_t lat : {one_frame_us, std::int64_t(20'000), std::int64_t(100'000)}) {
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
        EXPECT_LE(s->stats.max_latency_frames, s->records.empty() ? 0u : std::uint32_t(double(lat) * t->rate_hz / 1e6 + 1e-9));
        if (lat == 100'000) {
          raw += double(t->frames * t->marker_count() * 12);
          bytes += double(encoded_bytes(*s));
        }
      }
    }
    std::printf("[ codec ] %.1f cm, 100 ms: aggregate byte ratio %.2fx\n", cm, raw / bytes);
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
