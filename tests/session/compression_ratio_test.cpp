// The one ratio (docs/protocol.md §9.9): its arithmetic, and that the session pipeline's base is
// the frame span a reader of its file sees, dropped frames included.
#include "knotstream/session/compression_ratio.hpp"

#include <gtest/gtest.h>

#include <variant>

#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/session/session_pipeline.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/frames.hpp"

namespace knotstream::session {
namespace {

TEST(CompressionRatio, IsRawFloat32XyzOverStoredAndOverPayloadBytes) {
  // Capture0002 at 0.5 cm as `knotstream compress` wrote it: 661 frames x 18 markers.
  const auto r = measure_ratio(661, 18, 2738, 2330);
  EXPECT_EQ(r.raw_bytes, 661u * 18u * 12u);
  EXPECT_DOUBLE_EQ(r.stored(), 142776.0 / 2738.0);
  EXPECT_DOUBLE_EQ(r.payload(), 142776.0 / 2330.0);
  EXPECT_EQ(describe(r), "52.1x (payload 61.3x)");
  // Nothing stored yet, or no payload yet: no ratio, not a division by zero.
  const compression_ratio empty{raw_xyz_bytes(10, 3), 0, 0};
  EXPECT_EQ(empty.stored(), 0.0);
  EXPECT_EQ(empty.payload(), 0.0);
  EXPECT_EQ(describe(empty), "- (payload -)");
}

source_identity identity_of(const trajectory& t) { auto id = source_identity::of(t);
  id.device_model = "replay";
  id.device_serial = "test";
  return id; }

using test::frame_of;

// The frame span and channel count as a reader of the records finds them.
struct span {
  std::uint64_t frames = 0, channels = 0;
};
span span_of(const std::vector<protocol::record>& records) {
  std::uint64_t first = 0, end = 0, channels = 0;
  for (const auto& r : records) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) {
      first = d->first_frame;
      channels = d->labels.size();
    } else if (const auto* k = std::get_if<protocol::knots>(&r.body)) {
      end = k->frame_end;
    }
  }
  return {end - first, channels};
}

TEST(CompressionRatio, ACompressedFilesBaseIsItsRowsAndMarkersAndWhatItsReaderCounts) {
  auto t = formats::load_recording(test::bundled_recording());
  ASSERT_TRUE(t.ok()) << t.err().describe();
  pipeline_config pc;
  pc.error_bound_mm = 5.0;
  auto file = compress_to_recording(*t, pc, identity_of(*t));
  ASSERT_TRUE(file.ok()) << file.err().describe();
  const auto contents = protocol::read_recording(file->bytes);
  ASSERT_FALSE(contents.failure);
  const auto s = span_of(contents.records);
  EXPECT_EQ(s.frames, t->frames);
  EXPECT_EQ(s.channels, t->marker_count());
  EXPECT_EQ(file->counters.raw_bytes, raw_xyz_bytes(t->frames, t->marker_count()));
  const auto r = measure_ratio(s.frames, s.channels, file->bytes.size(), file->counters.payload_bytes);
  EXPECT_GT(r.stored(), 1.0);
  // The file holds the payload and more: its ratio is the smaller.
  EXPECT_LT(r.stored(), r.payload());
  EXPECT_DOUBLE_EQ(r.payload(), file->counters.payload_ratio());
}

TEST(CompressionRatio, DroppedFramesAreInTheSpanLikeTheRowsDecodeWritesForThem) {
  auto t = formats::load_recording(test::bundled_recording());
  ASSERT_TRUE(t.ok()) << t.err().describe();
  auto p = session_pipeline::create(pipeline_config{}, identity_of(*t));
  ASSERT_TRUE(p.ok()) << p.err().message;
  std::vector<logged_record> recs;
  // Frames 100..149 never arrive: the counter jumps over them (a DROP).
  constexpr std::uint64_t k_lost = 50;
  for (std::size_t i = 0; i < t->frames; ++i) {
    if (i >= 100 && i < 100 + k_lost) continue;
    p->push(frame_of(*t, i, 7000 + i), 0, recs);
  }
  p->finish(protocol::end_reason::source_ended, recs);
  const auto& c = p->counters();
  EXPECT_EQ(c.frames_in, t->frames - k_lost);
  EXPECT_EQ(c.frames_dropped, k_lost);
  std::vector<std::uint8_t> bytes;
  for (const auto& r : recs) bytes.insert(bytes.end(), r.bytes->begin(), r.bytes->end());
  protocol::record_decoder dec(protocol::decoder_options{false, protocol::k_max_body_length, true});
  std::vector<protocol::record> records;
  const auto fed = dec.feed(bytes, records);
  ASSERT_NE(fed.status, protocol::decode_status::error) << (fed.failure ? fed.failure->describe() : "");
  ASSERT_EQ(records.size(), recs.size());
  const auto s = span_of(records);
  EXPECT_EQ(s.frames, t->frames);
  EXPECT_EQ(c.raw_bytes, raw_xyz_bytes(s.frames, s.channels));
}

}  // namespace
}  // namespace knotstream::session
