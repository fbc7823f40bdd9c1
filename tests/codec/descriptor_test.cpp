#include <gtest/gtest.h>

#include "knotstream/codec/descriptor.hpp"

using namespace knotstream::codec;

namespace {
codec_descriptor sample() {
  codec_descriptor d;
  d.error_bound_mm = 5;
  d.position_step_mm = 4.5;
  d.tangent_divisor = 3;
  d.rate_hz = 65.036;
  d.channel_count = 311;
  d.max_latency_frames = 6;
  d.batch_frames = 6;
  d.first_frame_number = 984;
  return d;
}
}  // namespace

TEST(Descriptor, RoundTripsEveryField) {
  const auto d = sample();
  const auto bytes = serialize(d);
  ASSERT_EQ(bytes.size(), k_descriptor_size);
  auto p = parse_descriptor(bytes);
  ASSERT_TRUE(p.ok()) << p.err().describe();
  EXPECT_EQ(p->error_bound_mm, 5);
  EXPECT_EQ(p->position_step_mm, 4.5);
  EXPECT_EQ(p->tangent_divisor, 3u);
  EXPECT_EQ(p->rate_hz, 65.036);
  EXPECT_EQ(p->channel_count, 311u);
  EXPECT_EQ(p->max_latency_frames, 6u);
  EXPECT_EQ(p->batch_frames, 6u);
  EXPECT_EQ(p->first_frame_number, 984);
}

TEST(Descriptor, GoldenBytes) {
  const auto b = serialize(sample());
  // Magic, version 3 (the current one), kind 1, two reserved zeros; error bound 5.0 as little-endian IEEE double.
  const std::uint8_t head[16] = {'K', 'S', 'C', 'D', 3, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0x14, 0x40};
  for (int i = 0; i < 16; ++i) EXPECT_EQ(b[std::size_t(i)], head[i]) << i;
  EXPECT_EQ(b[36], 311 & 0xFF);
  EXPECT_EQ(b[37], 311 >> 8);
}

TEST(Descriptor, RejectsMalformed) {
  auto b = serialize(sample());
  EXPECT_FALSE(parse_descriptor(std::span(b).first(63)).ok());
  auto bad = b;
  bad[0] = 'X';
  EXPECT_FALSE(parse_descriptor(bad).ok());
  bad = b;
  bad[4] = 0;
  EXPECT_FALSE(parse_descriptor(bad).ok());
  bad[4] = k_codec_version + 1;
  EXPECT_FALSE(parse_descriptor(bad).ok());
  bad[4] = k_codec_oldest_version;  // older layouts still parse
  EXPECT_TRUE(parse_descriptor(bad).ok());
  bad = b;
  bad[60] = 1;
  EXPECT_FALSE(parse_descriptor(bad).ok());
  auto d = sample();
  d.channel_count = 0;  // a stream of no channels (a session of analog data alone) parses
  EXPECT_TRUE(parse_descriptor(serialize(d)).ok());
  d.channel_count = k_max_channels + 1;
  EXPECT_FALSE(parse_descriptor(serialize(d)).ok());
  d = sample();
  d.error_bound_mm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(parse_descriptor(serialize(d)).ok());
  d = sample();
  d.position_step_mm = 11;  // more than twice the bound
  EXPECT_FALSE(parse_descriptor(serialize(d)).ok());
}
