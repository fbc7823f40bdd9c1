// The wire format pinned by golden bytes, and every payload round-tripped.
#include <gtest/gtest.h>

#include <cmath>
#include <string_view>

#include "knotstream/packets/link_budget.hpp"
#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/packet_decoder.hpp"

namespace kp = knotstream::packets;

namespace {

std::span<const std::uint8_t> bytes_of(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

kp::packet single_packet(kp::packet_decoder& d, const std::vector<std::uint8_t>& bytes) {
  d.feed(bytes);
  auto p = d.next();
  EXPECT_TRUE(p.has_value());
  EXPECT_FALSE(d.next().has_value());
  return p.value_or(kp::packet{});
}

}  // namespace

TEST(Wire, CrcCheckValues) {
  EXPECT_EQ(kp::crc16_ccitt(bytes_of("123456789")), 0x29B1);
  EXPECT_EQ(kp::crc32(bytes_of("123456789")), 0xCBF43926u);
  // Continuing a CRC over two pieces equals one pass.
  EXPECT_EQ(kp::crc32(bytes_of("56789"), kp::crc32(bytes_of("1234"))), 0xCBF43926u);
}

TEST(Wire, SetRateGoldenBytes) {
  std::vector<std::uint8_t> out;
  kp::append_set_rate(out, 7, 240);
  const std::vector<std::uint8_t> golden{0xA5, 0x5A, 0x13, 0x07, 0x02, 0x00, 0x2C,
                                         0x9C, 0xF0, 0x00, 0xE9, 0x7B, 0x8D, 0x3B};
  EXPECT_EQ(out, golden);
}

TEST(Wire, FrameRoundTripInEveryEncoding) {
  knotstream::frame f;
  f.counter = 0x1'2345'6789;  // only the low 32 bits travel
  f.device_time_us = 123456789012;
  f.positions_mm = {{1.234, -5678.9, 0.005}, {1e9, 0, 0}, {3, 4, 5}, {-83886.07, 83886.07, 0}};
  f.status = {knotstream::marker_status::visible, knotstream::marker_status::visible,
              knotstream::marker_status::occluded, knotstream::marker_status::low_quality};
  for (auto e : {kp::encoding::int32_centi_mm, kp::encoding::float32_mm, kp::encoding::int24_centi_mm}) {
    SCOPED_TRACE(kp::encoding_name(e));
    std::vector<std::uint8_t> out;
    const std::size_t demoted = kp::append_frame(out, f, e);
    EXPECT_EQ(out.size(), kp::frame_packet_size(4, e));
    // 1e9 mm fits int32 centi-mm? 1e11 does not; it fits float32.
    EXPECT_EQ(demoted, e == kp::encoding::float32_mm ? 0u : 1u);
    kp::packet_decoder d;
    const kp::packet p = single_packet(d, out);
    ASSERT_EQ(p.id, kp::msg_id::frame);
    knotstream::frame g;
    ASSERT_TRUE(kp::parse_frame(p.payload, g).ok());
    EXPECT_EQ(g.counter, 0x2345'6789u);
    EXPECT_EQ(g.device_time_us, f.device_time_us);
    ASSERT_EQ(g.marker_count(), 4u);
    EXPECT_EQ(g.positions_mm[0].x, *kp::representable(1.234, e));
    EXPECT_EQ(g.positions_mm[0].y, *kp::representable(-5678.9, e));
    EXPECT_EQ(g.positions_mm[0].z, *kp::representable(0.005, e));
    if (e != kp::encoding::float32_mm) {
      EXPECT_EQ(g.positions_mm[0].z, 0.01);  // half away from zero
    }
    EXPECT_EQ(g.status[1], e == kp::encoding::float32_mm ? knotstream::marker_status::visible
                                                         : knotstream::marker_status::occluded);
    EXPECT_EQ(g.status[2], knotstream::marker_status::occluded);
    EXPECT_TRUE(std::isnan(g.positions_mm[2].x));
    EXPECT_FALSE(g.valid(2));
    EXPECT_EQ(g.status[3], knotstream::marker_status::low_quality);
    EXPECT_EQ(g.positions_mm[3].x, *kp::representable(-83886.07, e));
  }
}

TEST(Wire, Int24RangeLimits) {
  EXPECT_TRUE(kp::representable(83886.07, kp::encoding::int24_centi_mm).has_value());
  EXPECT_FALSE(kp::representable(83886.08, kp::encoding::int24_centi_mm).has_value());
  EXPECT_FALSE(kp::representable(NAN, kp::encoding::int32_centi_mm).has_value());
}

TEST(Wire, MalformedFramePayloadsAreErrors) {
  knotstream::frame f;
  f.positions_mm = {{1, 2, 3}};
  f.status = {knotstream::marker_status::visible};
  std::vector<std::uint8_t> out;
  kp::append_frame(out, f, kp::encoding::int32_centi_mm);
  std::vector<std::uint8_t> payload(out.begin() + 8, out.end() - 4);
  knotstream::frame g;
  ASSERT_TRUE(kp::parse_frame(payload, g).ok());
  auto bad = payload;
  bad[14] = 9;  // encoding
  EXPECT_FALSE(kp::parse_frame(bad, g).ok());
  bad = payload;
  bad.back() = 3;  // status
  EXPECT_FALSE(kp::parse_frame(bad, g).ok());
  bad = payload;
  bad.pop_back();  // length
  EXPECT_FALSE(kp::parse_frame(bad, g).ok());
  bad = payload;
  bad[12] = 2;  // marker count disagrees with the length
  EXPECT_FALSE(kp::parse_frame(bad, g).ok());
}

TEST(Wire, RepliesRoundTrip) {
  kp::identity id;
  id.serial = "SN-42";
  id.firmware = "1.2.3";
  id.frame_encoding = kp::encoding::int24_centi_mm;
  id.rate_hz = 240;
  id.link_baud = 12'000'000;
  id.labels = {"LASI", "RASI", std::string(40, 'x')};
  std::vector<std::uint8_t> out;
  kp::append_identify_reply(out, 3, id);
  kp::packet_decoder d;
  kp::packet p = single_packet(d, out);
  EXPECT_EQ(p.id, kp::msg_id::identify_reply);
  EXPECT_EQ(p.seq, 3);
  auto got = kp::parse_identify_reply(p.payload);
  ASSERT_TRUE(got.ok()) << got.err().describe();
  EXPECT_EQ(got->model, "DVMC-8820");
  EXPECT_EQ(got->serial, "SN-42");
  EXPECT_EQ(got->firmware, "1.2.3");
  EXPECT_EQ(got->frame_encoding, kp::encoding::int24_centi_mm);
  EXPECT_EQ(got->rate_hz, 240);
  EXPECT_EQ(got->link_baud, 12'000'000u);
  ASSERT_EQ(got->labels.size(), 3u);
  EXPECT_EQ(got->labels[2], std::string(24, 'x'));
  // Truncated identify replies are errors, not crashes.
  for (std::size_t cut = 0; cut < p.payload.size(); ++cut) {
    EXPECT_FALSE(kp::parse_identify_reply(p.payload.first(cut)).ok()) << cut;
  }

  out.clear();
  kp::append_status_reply(out, 4, kp::device_status{true, 500, 0xFFFFFFFEu, 99, 2});
  kp::packet_decoder d2;
  p = single_packet(d2, out);
  auto st = kp::parse_status_reply(p.payload);
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st->streaming);
  EXPECT_EQ(st->rate_hz, 500);
  EXPECT_EQ(st->next_counter, 0xFFFFFFFEu);
  EXPECT_EQ(st->device_time_us, 99u);
  EXPECT_EQ(st->frames_lost, 2u);

  out.clear();
  kp::append_error(out, 5, kp::error_reply{0x13, kp::error_code::link_capacity, "too fast"});
  kp::packet_decoder d3;
  p = single_packet(d3, out);
  auto er = kp::parse_error(p.payload);
  ASSERT_TRUE(er.ok());
  EXPECT_EQ(er->refused, 0x13);
  EXPECT_EQ(er->code, kp::error_code::link_capacity);
  EXPECT_EQ(er->text, "too fast");
}

TEST(LinkBudget, MatchesTheSpecTable) {
  // docs/device.md §4: 100 markers at 1000 Hz need 13.28 Mbaud in int32, 10.28 Mbaud in int24.
  auto n = kp::link_budget(12'000'000, 100, kp::encoding::int32_centi_mm, 1000);
  EXPECT_EQ(n.bytes_per_frame, 1328);
  EXPECT_DOUBLE_EQ(n.needed_baud, 13'280'000);
  EXPECT_FALSE(n.fits);
  EXPECT_TRUE(kp::link_budget(12'000'000, 100, kp::encoding::int24_centi_mm, 1000).fits);
  EXPECT_EQ(kp::max_markers(12'000'000, kp::encoding::int24_centi_mm, 1000), 105u);
  EXPECT_TRUE(kp::link_budget(0, 1024, kp::encoding::int32_centi_mm, 1000).fits);  // USB
  EXPECT_FALSE(kp::link_budget(115'200, 18, kp::encoding::int32_centi_mm, 60).fits);
  EXPECT_TRUE(kp::link_budget(921'600, 18, kp::encoding::int32_centi_mm, 240).fits);
  auto r = kp::check_link(4'000'000, 200, kp::encoding::int32_centi_mm, 1000);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.err().message.find("USB"), std::string::npos);
  EXPECT_NE(r.err().message.find("4000000 baud"), std::string::npos);
}
