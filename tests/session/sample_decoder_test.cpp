// Codec batches carried in protocol records, through the stream decoder and the sample decoder:
// every valid sample comes back within the error bound, gaps come back invalid, and a client that
// joins late at a SYNC decodes the same frames as one that saw everything.
#include <gtest/gtest.h>

#include <cmath>

#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/codec/stream_encoder.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::session {
namespace {

namespace proto = knotstream::protocol;

constexpr std::uint32_t k_channels = 3;
constexpr std::int64_t k_frames = 600;
constexpr double k_bound = 0.5;

vec3 truth(std::uint32_t c, std::int64_t f) {
  const double t = double(f) / 100.0;
  return {100.0 * std::sin(t + c), 50.0 * std::cos(0.7 * t) + 10.0 * c, 1000.0 + 20.0 * std::sin(2.0 * t)};
}
bool seen(std::uint32_t c, std::int64_t f) { return !(c == 1 && f >= 200 && f < 260); }

struct encoded_session {
  std::vector<proto::message> records;
  std::size_t sync_index = 0;  // position of the mid-session SYNC
};

encoded_session encode_session() {
  codec::encoder_config cfg;
  cfg.error_bound_mm = k_bound;
  cfg.rate_hz = 100;
  cfg.channel_count = k_channels;
  auto enc = codec::stream_encoder::create(cfg);
  EXPECT_TRUE(enc.ok()) << enc.err().describe();
  encoded_session s;
  std::uint64_t seq = 1;
  proto::descriptor d;
  d.seq = seq++;
  d.session.fill(4);
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 0;
  d.error_bound_mm = k_bound;
  d.labels = {"A", "B", "C"};
  d.codec_descriptor = codec::serialize(enc->descriptor());
  s.records.emplace_back(d);
  std::uint64_t last_end = 0;
  auto add = [&](const std::vector<codec::batch>& batches) {
    for (const auto& b : batches) {
      const auto begin = std::max<std::uint64_t>(last_end, std::uint64_t(b.first_frame));
      const auto end = std::max<std::uint64_t>(begin, std::uint64_t(b.last_frame + 1));
      s.records.emplace_back(proto::knots{seq++, 1, begin, end, b.payload});
      last_end = end;
    }
  };
  for (std::int64_t f = 0; f < k_frames; ++f) {
    if (f == 300) {
      s.sync_index = s.records.size();
      s.records.emplace_back(proto::sync{seq++, 1, std::uint64_t(f), enc->sync_state()});
    }
    std::vector<vec3> pos(k_channels);
    std::vector<std::uint8_t> valid(k_channels);
    for (std::uint32_t c = 0; c < k_channels; ++c) {
      pos[c] = truth(c, f);
      valid[c] = seen(c, f) ? 1 : 0;
    }
    std::vector<codec::batch> out;
    EXPECT_TRUE(enc->push(f, pos, valid, out).ok());
    add(out);
  }
  std::vector<codec::batch> out;
  enc->finish(out);
  add(out);
  s.records.emplace_back(proto::end{seq++, proto::end_reason::source_ended, k_frames, 0, 0, 0});
  return s;
}

// Through the wire: encode records to bytes and decode them with the protocol decoder.
std::vector<proto::record> over_the_wire(const std::vector<proto::message>& ms) {
  std::vector<std::uint8_t> bytes;
  proto::encode_preamble(bytes);
  for (const auto& m : ms) EXPECT_TRUE(proto::encode(m, bytes).ok());
  proto::record_decoder dec;
  std::vector<proto::record> out;
  const auto r = dec.feed(bytes, out);
  EXPECT_EQ(r.status, proto::decode_status::need_more) << (r.failure ? r.failure->describe() : "");
  return out;
}

std::vector<decoded_frame> decode(const std::vector<proto::record>& records) {
  sample_decoder sd;
  std::vector<decoded_frame> frames;
  for (const auto& r : records) {
    auto ok = sd.on_record(r, frames);
    EXPECT_TRUE(ok.ok()) << ok.err().describe();
  }
  sd.finish(frames);
  return frames;
}

TEST(SampleDecoder, ReconstructsEveryFrameWithinTheBound) {
  const auto s = encode_session();
  const auto frames = decode(over_the_wire(s.records));
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.front().frame, 0u);
  EXPECT_EQ(frames.back().frame, std::uint64_t(k_frames - 1));
  ASSERT_EQ(frames.size(), std::size_t(k_frames));
  for (const auto& f : frames) {
    for (std::uint32_t c = 0; c < k_channels; ++c) {
      const auto fi = std::int64_t(f.frame);
      ASSERT_EQ(f.valid[c] != 0, seen(c, fi)) << "frame " << fi << " channel " << c;
      if (f.valid[c]) {
        ASSERT_LE(distance(f.positions_mm[c], truth(c, fi)), k_bound + 1e-9) << fi;
      }
    }
  }
}

TEST(SampleDecoder, LateJoinAtASyncPointDecodesTheSameFrames) {
  const auto s = encode_session();
  const auto full = decode(over_the_wire(s.records));
  // What a late joiner receives: the descriptor, a SKIP of everything before the SYNC, then the rest.
  std::vector<proto::message> late{s.records[0]};
  const auto first = *proto::session_seq(s.records[0]);
  const auto sync_seq = *proto::session_seq(s.records[s.sync_index]);
  late.emplace_back(proto::skip{first + 1, sync_seq, proto::skip_reason::late_join});
  late.insert(late.end(), s.records.begin() + std::ptrdiff_t(s.sync_index), s.records.end());
  const auto joined = decode(over_the_wire(late));
  ASSERT_FALSE(joined.empty());
  EXPECT_EQ(joined.front().frame, 300u);
  ASSERT_EQ(joined.size(), std::size_t(k_frames - 300));
  for (std::size_t i = 0; i < joined.size(); ++i) {
    const auto& a = full[300 + i];
    const auto& b = joined[i];
    ASSERT_EQ(a.frame, b.frame);
    ASSERT_EQ(a.valid, b.valid);
    for (std::uint32_t c = 0; c < k_channels; ++c)
      if (a.valid[c]) {
        ASSERT_EQ(a.positions_mm[c], b.positions_mm[c]) << a.frame;
      }
  }
}

}  // namespace
}  // namespace knotstream::session
