// A real session end to end: the bundled recording is compressed by the codec's stream encoder,
// carried in protocol records through a recording file on disk and through a byte stream, then
// decoded back to frames. Records survive both paths identically and every sample comes back
// within the error bound, with gaps where the source had gaps.
#include <gtest/gtest.h>

#include <filesystem>

#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/codec/stream_encoder.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/test/corpus.hpp"

namespace knotstream::client {
namespace {

namespace proto = knotstream::protocol;

constexpr double k_bound = 0.5;

std::vector<proto::message> encode_session(const trajectory& t, codec::encoder_stats& stats) {
  codec::encoder_config cfg;
  cfg.error_bound_mm = k_bound;
  cfg.rate_hz = t.rate_hz;
  cfg.channel_count = std::uint32_t(t.marker_count());
  cfg.first_frame_number = t.first_frame;
  auto enc = codec::stream_encoder::create(cfg);
  EXPECT_TRUE(enc.ok()) << enc.err().describe();
  std::vector<proto::message> out;
  std::uint64_t seq = 1000;
  proto::descriptor d;
  d.seq = seq++;
  d.session.fill(0x5A);
  d.epoch = 1;
  d.rate_hz = t.rate_hz;
  d.first_frame = 0;
  d.error_bound_mm = k_bound;
  d.device_model = "bundled recording";
  d.labels = t.labels;
  d.codec_descriptor = codec::serialize(enc->descriptor());
  out.emplace_back(d);
  auto add = [&](std::vector<codec::batch>& batches) {
    for (auto& b : batches) {
      out.emplace_back(proto::knots{seq++, 1, std::uint64_t(b.first_frame), std::uint64_t(b.last_frame + 1),
                                    std::move(b.payload)});
      for (const auto& g : b.gaps)
        out.emplace_back(proto::gap{seq++, 1, std::uint16_t(g.channel), std::uint64_t(g.first), std::uint64_t(g.last + 1)});
    }
    batches.clear();
  };
  const auto sync_every = std::max<std::size_t>(1, std::size_t(t.rate_hz));
  std::vector<codec::batch> batches;
  const std::size_t m = t.marker_count();
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (f > 0 && f % sync_every == 0)
      out.emplace_back(proto::sync{seq++, 1, std::uint64_t(f), enc->sync_state()});
    const std::span<const vec3> pos(t.positions_mm.data() + f * m, m);
    const std::span<const std::uint8_t> valid(t.valid.data() + f * m, m);
    EXPECT_TRUE(enc->push(std::int64_t(f), pos, valid, batches).ok());
    add(batches);
  }
  enc->finish(batches);
  add(batches);
  stats = enc->stats();
  out.emplace_back(proto::end{seq++, proto::end_reason::source_ended, t.frames, 0, stats.batches, stats.payload_bytes});
  return out;
}

TEST(RealSession, BundledRecordingThroughFileAndStream) {
  const auto path = knotstream::test::bundled_recording();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "bundled recording missing: " << path;
  auto t = formats::load_recording(path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  codec::encoder_stats stats;
  const auto session = encode_session(*t, stats);

  // Path 1: a recording file on disk.
  const auto file = std::filesystem::temp_directory_path() / "knotstream_real_session_test.ksr";
  {
    recording_file_writer w;
    ASSERT_TRUE(w.create(file).ok());
    for (const auto& m : session) ASSERT_TRUE(w.append(m).ok());
    ASSERT_TRUE(w.close().ok());
  }
  std::vector<proto::record> from_file;
  auto summary = read_recording_file(file, [&](const proto::record& r) { from_file.push_back(r); });
  std::filesystem::remove(file);
  ASSERT_TRUE(summary.ok());
  ASSERT_FALSE(summary->corruption);
  ASSERT_EQ(from_file.size(), session.size() + 1);  // + INDEX
  for (std::size_t i = 0; i < session.size(); ++i) {
    // A version 2 file writes a SYNC of a reader in step bare: its state left out.
    const auto* bare = std::get_if<proto::sync>(&from_file[i].body);
    if (bare != nullptr && bare->state.empty()) {
      const auto& y = std::get<proto::sync>(session[i]);
      ASSERT_TRUE(bare->seq == y.seq && bare->frame == y.frame) << i;
      continue;
    }
    ASSERT_TRUE(from_file[i].body == session[i]) << i;
  }

  // Path 2: a byte stream fed in TCP-sized pieces.
  std::vector<std::uint8_t> bytes;
  proto::encode_preamble(bytes);
  for (const auto& m : session) ASSERT_TRUE(proto::encode(m, bytes).ok());
  proto::record_decoder dec;
  std::vector<proto::record> from_stream;
  for (std::size_t at = 0; at < bytes.size(); at += 1448)
    ASSERT_EQ(dec.feed(std::span(bytes).subspan(at, std::min<std::size_t>(1448, bytes.size() - at)), from_stream).status,
              proto::decode_status::need_more);
  ASSERT_EQ(from_stream.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) ASSERT_TRUE(from_stream[i].body == session[i]) << i;

  // Decode the frames and compare with the source.
  session::sample_decoder sd;
  std::vector<session::decoded_frame> frames;
  for (const auto& r : from_file) ASSERT_TRUE(sd.on_record(r, frames).ok());
  sd.finish(frames);
  ASSERT_EQ(frames.size(), t->frames);
  std::size_t checked = 0;
  for (std::size_t f = 0; f < t->frames; ++f) {
    ASSERT_EQ(frames[f].frame, f);
    for (std::size_t c = 0; c < t->marker_count(); ++c) {
      if (!t->is_valid(f, c)) {
        ASSERT_EQ(frames[f].valid[c], 0) << "frame " << f << " marker " << c;
        continue;
      }
      if (stats.out_of_range == 0) {
        ASSERT_EQ(frames[f].valid[c], 1) << "frame " << f << " marker " << c;
      }
      if (frames[f].valid[c]) {
        ASSERT_LE(distance(frames[f].positions_mm[c], t->at(f, c)), k_bound + 1e-9) << "frame " << f << " marker " << c;
        ++checked;
      }
    }
  }
  const double raw_bytes = double(t->frames * t->marker_count()) * 3 * sizeof(float);
  std::printf("real session: %zu frames x %zu markers, %zu samples checked, %zu records, %zu stream bytes "
              "(ratio vs float32 xyz: %.1f)\n",
              t->frames, t->marker_count(), checked, session.size(), bytes.size(), raw_bytes / double(bytes.size()));
}

}  // namespace
}  // namespace knotstream::client
