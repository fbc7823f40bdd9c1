// Batches shorter than the latency (what knotstreamd's codec.batch_interval asks for): on real
// recordings both bounds still hold, through the decoder, batch by batch, and the window's work is
// spread over the batches instead of falling on one (the channels' staggered turns).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/test/corpus.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {

struct batch_run {
  std::uint32_t latency_frames = 0;
  std::uint32_t max_batch_knots = 0;  // over every batch but the final flush
  std::size_t batches = 0;
};

// Encode `t` with `batch_frames` (0: one batch per latency window), decode batch by batch and check after each batch emitted at
// frame L that every valid sample of frame L - latency is already decodable within the bound.
batch_run check_short_batches(const trajectory& t, double bound_mm, std::uint32_t batch_frames) {
  compress_options o;
  o.config.error_bound_mm = bound_mm;
  o.config.max_latency = std::chrono::microseconds(100'000);
  o.config.batch_frames = batch_frames;
  auto s = compress_trajectory(t, o);
  EXPECT_TRUE(s.ok()) << s.err().describe();
  if (!s.ok()) return {};
  auto dec = knot_decoder::create(s->descriptor);
  EXPECT_TRUE(dec.ok());
  if (!dec.ok()) return {};
  batch_run r;
  r.latency_frames = dec->descriptor().max_latency_frames;
  // 0 asks for a batch per window.
  const std::uint32_t want = batch_frames == 0 ? r.latency_frames : batch_frames;
  EXPECT_EQ(dec->descriptor().batch_frames, std::min(want, std::max(1u, r.latency_frames)));
  const std::size_t n = t.marker_count();
  std::size_t late = 0;
  for (std::size_t i = 0; i < s->records.size(); ++i) {
    const auto& rec = s->records[i];
    EXPECT_EQ(rec.type, stream_record::kind::batch);
    auto k = dec->decode_batch(rec.bytes);
    EXPECT_TRUE(k.ok()) << k.err().describe();
    if (!k.ok()) return r;
    ++r.batches;
    if (i + 1 < s->records.size()) r.max_batch_knots = std::max(r.max_batch_knots, rec.knots);
    const std::int64_t f = rec.last_frame - std::int64_t(r.latency_frames);
    if (f < 0) continue;
    for (std::size_t m = 0; m < n; ++m) {
      const std::size_t j = t.index(std::size_t(f), m);
      if (!t.valid[j] || !t.positions_mm[j].finite()) continue;
      const auto p = dec->sample(m, f);
      if (!p || !(distance(*p, t.positions_mm[j]) <= bound_mm)) ++late;
    }
  }
  EXPECT_EQ(late, 0u) << "samples not final within the latency";
  auto d = decompress_stream(*s, t.frames, t.labels);
  EXPECT_TRUE(d.ok());
  if (!d.ok()) return r;
  const auto e = compare(t, *d, bound_mm);
  EXPECT_EQ(e.violations, 0u);
  EXPECT_EQ(e.validity_mismatches, 0u);
  EXPECT_LE(s->stats.max_latency_frames, r.latency_frames);
  return r;
}

}  // namespace

TEST(CodecBatches, OneFrameBatchesKeepBothBoundsOnEveryRecording) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto files = test::corpus_files(".c3d");
  ASSERT_FALSE(files.empty());
  for (const auto& path : files) {
    SCOPED_TRACE(path.filename().string());
    auto t = formats::load_recording(path);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    check_short_batches(*t, 5.0, 1);
  }
}

// At session start every channel begins together; without staggered turns, channels whose
// segments span the window commit on the same batch again every `latency` frames (measured before
// the turns: 290 of RCH.08's 311 channels' knots and 122 of ti003's 124 in one batch).
TEST(CodecBatches, ShortBatchesSpreadTheChannelsCommitsOverTheWindow) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const char* name : {"RCH.08.c3d", "ti003.c3d", "marche281.c3d"}) {
    SCOPED_TRACE(name);
    auto t = formats::load_recording(test::corpus_dir() / name);
    ASSERT_TRUE(t.ok()) << t.err().describe();
    const auto whole = check_short_batches(*t, 5.0, 0);
    const auto one = check_short_batches(*t, 5.0, 1);
    ASSERT_GE(one.latency_frames, 10u);
    EXPECT_GT(one.batches, 5 * whole.batches);
    // A quarter of the channels is 2.5× the even share at 10 turns per window.
    EXPECT_LE(one.max_batch_knots, t->marker_count() / 4) << "of " << one.batches << " batches";
    EXPECT_GT(whole.max_batch_knots, t->marker_count() / 2);
    std::printf("[ codec ] %s: most knots in one batch %u of %zu channels (%zu batches), %u at a batch per window (%zu)\n",
                name, one.max_batch_knots, t->marker_count(), one.batches, whole.max_batch_knots, whole.batches);
  }
}
