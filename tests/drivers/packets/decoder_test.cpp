// The incremental decoder: any chunking, garbage, CRC failures, counter gaps and wrap-around.
#include <gtest/gtest.h>

#include <random>

#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/frame_decoder.hpp"

namespace kp = knotstream::packets;
using knotstream::frame;
using knotstream::marker_status;

namespace {

/// Records everything a stream decoder hands on.
struct collector : kp::stream_handler {
  std::vector<frame> frames;
  std::vector<kp::dropped_range> dropped;
  std::vector<kp::msg_id> replies;
  void on_frame(frame& f) override { frames.push_back(f); }
  void on_dropped(const kp::dropped_range& r) override { dropped.push_back(r); }
  void on_reply(const kp::packet& p) override { replies.push_back(p.id); }
};

frame make_frame(std::uint64_t counter, std::size_t markers) {
  frame f;
  f.counter = counter;
  f.device_time_us = counter * 4167;
  for (std::size_t m = 0; m < markers; ++m) {
    const double t = static_cast<double>(counter) * 0.01 + static_cast<double>(m);
    // Values on the 0.01 mm grid, as a receiver gets them back.
    auto q = [](double v) { return *kp::representable(v, kp::encoding::int32_centi_mm); };
    f.positions_mm.push_back({q(10 * std::sin(t)), q(700 * std::cos(t)), q(static_cast<double>(m) * 12.34)});
    f.status.push_back((counter + m) % 7 == 0 ? marker_status::occluded : marker_status::visible);
  }
  return f;
}

void expect_same(const frame& got, const frame& want) {
  ASSERT_EQ(got.marker_count(), want.marker_count());
  EXPECT_EQ(got.device_time_us, want.device_time_us);
  for (std::size_t m = 0; m < want.marker_count(); ++m) {
    ASSERT_EQ(got.status[m], want.status[m]) << m;
    if (want.status[m] == marker_status::occluded) continue;
    EXPECT_EQ(got.positions_mm[m], want.positions_mm[m]) << m;  // values are exact at 0.01 mm
  }
}

std::vector<std::uint8_t> stream_of(const std::vector<frame>& frames, kp::encoding e) {
  std::vector<std::uint8_t> bytes;
  for (const frame& f : frames) kp::append_frame(bytes, f, e);
  return bytes;
}

}  // namespace

TEST(PacketDecoder, EveryChunkingYieldsTheSameFrames) {
  std::vector<frame> want;
  for (std::uint64_t c = 0; c < 60; ++c) want.push_back(make_frame(c, 7));
  const auto bytes = stream_of(want, kp::encoding::int32_centi_mm);
  std::mt19937 rng(11);
  for (int mode = 0; mode < 4; ++mode) {
    SCOPED_TRACE(mode);
    kp::frame_decoder d;
    collector out;
    std::size_t pos = 0;
    while (pos < bytes.size()) {
      std::size_t n = 1;
      if (mode == 1) n = std::uniform_int_distribution<std::size_t>(1, 300)(rng);
      if (mode == 2) n = std::uniform_int_distribution<std::size_t>(1, 5)(rng);
      if (mode == 3) n = bytes.size();
      n = std::min(n, bytes.size() - pos);
      d.feed(std::span(bytes).subspan(pos, n), out);
      pos += n;
    }
    ASSERT_EQ(out.frames.size(), want.size());
    for (std::size_t i = 0; i < want.size(); ++i) {
      EXPECT_EQ(out.frames[i].counter, i);
      expect_same(out.frames[i], want[i]);
    }
    EXPECT_TRUE(out.dropped.empty());
    const auto s = d.stats();
    EXPECT_EQ(s.packets.bytes_skipped, 0u);
    EXPECT_EQ(s.packets.crc_failures, 0u);
    EXPECT_EQ(s.frames, 60u);
  }
}

TEST(PacketDecoder, SplitAtEveryPoint) {
  const auto bytes = stream_of({make_frame(5, 3), make_frame(6, 3)}, kp::encoding::int24_centi_mm);
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    kp::frame_decoder d;
    collector out;
    d.feed(std::span(bytes).first(cut), out);
    d.feed(std::span(bytes).subspan(cut), out);
    ASSERT_EQ(out.frames.size(), 2u) << cut;
    EXPECT_EQ(out.frames[1].counter, 6u);
    EXPECT_EQ(d.stats().packets.bytes_skipped, 0u);
  }
}

TEST(PacketDecoder, ResynchronisesAfterGarbageAndCountsIt) {
  const auto good = stream_of({make_frame(1, 4)}, kp::encoding::int32_centi_mm);
  // Garbage that contains sync bytes and even a whole fake header with a wrong CRC-16.
  std::vector<std::uint8_t> bytes{0x00, 0xA5, 0x11, 0xA5, 0x5A, 0x01, 0x00, 0x10, 0x00, 0xDE, 0xAD, 0xA5};
  const std::size_t garbage = bytes.size();
  bytes.insert(bytes.end(), good.begin(), good.end());
  bytes.insert(bytes.end(), {0x5A, 0x5A});
  bytes.insert(bytes.end(), good.begin(), good.end());  // a duplicate: same counter
  for (std::size_t chunk : {std::size_t{1}, std::size_t{3}, bytes.size()}) {
    kp::frame_decoder d;
    collector out;
    for (std::size_t pos = 0; pos < bytes.size(); pos += chunk)
      d.feed(std::span(bytes).subspan(pos, std::min(chunk, bytes.size() - pos)), out);
    ASSERT_EQ(out.frames.size(), 1u);
    const auto s = d.stats();
    EXPECT_EQ(s.packets.bytes_skipped, garbage + 2);
    EXPECT_EQ(s.packets.header_errors, 1u);
    EXPECT_EQ(s.duplicate_frames, 1u);
    EXPECT_EQ(s.packets.bytes_in, bytes.size());
  }
}

TEST(PacketDecoder, RejectsBadCrcAndReportsTheGap) {
  std::vector<frame> frames;
  for (std::uint64_t c = 100; c < 110; ++c) frames.push_back(make_frame(c, 5));
  auto bytes = stream_of(frames, kp::encoding::int32_centi_mm);
  const std::size_t size = kp::frame_packet_size(5, kp::encoding::int32_centi_mm);
  bytes[3 * size + 20] ^= 0x10;            // payload bit of frame 103
  bytes[6 * size + size - 1] ^= 0x01;      // CRC bit of frame 106
  bytes[8 * size + 4] ^= 0x02;             // length bit of frame 108: the header check catches it
  kp::frame_decoder d;
  collector out;
  d.feed(bytes, out);
  ASSERT_EQ(out.frames.size(), 7u);
  const std::vector<kp::dropped_range> want{{103, 1}, {106, 1}, {108, 1}};
  EXPECT_EQ(out.dropped, want);
  const auto s = d.stats();
  EXPECT_EQ(s.packets.crc_failures, 2u);
  EXPECT_EQ(s.packets.bytes_rejected, 2 * size);
  EXPECT_EQ(s.packets.header_errors, 1u);
  EXPECT_EQ(s.packets.bytes_skipped, size);
  EXPECT_EQ(s.frames_dropped, 3u);
  for (const frame& f : out.frames) {
    EXPECT_NE(f.counter, 103u);
    expect_same(f, frames[f.counter - 100]);
  }
}

TEST(PacketDecoder, UnwrapsTheCounterAcrossTheWrap) {
  std::vector<frame> frames;
  for (std::uint64_t c = 0xFFFF'FFFDu; c < 0x1'0000'0003u; ++c)
    if (c != 0x1'0000'0000u) frames.push_back(make_frame(c, 2));  // lose the frame at the wrap
  kp::frame_decoder d;
  collector out;
  d.feed(stream_of(frames, kp::encoding::float32_mm), out);
  ASSERT_EQ(out.frames.size(), 5u);
  EXPECT_EQ(out.frames.back().counter, 0x1'0000'0002u);
  ASSERT_EQ(out.dropped.size(), 1u);
  EXPECT_EQ(out.dropped[0], (kp::dropped_range{0x1'0000'0000u, 1}));
  EXPECT_EQ(d.stats().counter_wraps, 1u);
}

TEST(PacketDecoder, CounterResetKeepsTheUnwrappedCounterMonotonic) {
  kp::frame_decoder d;
  collector out;
  d.feed(stream_of({make_frame(5000, 1), make_frame(5001, 1), make_frame(3, 1), make_frame(4, 1)},
                   kp::encoding::int32_centi_mm),
         out);
  ASSERT_EQ(out.frames.size(), 4u);
  EXPECT_EQ(out.frames[2].counter, 5002u);
  EXPECT_EQ(out.frames[3].counter, 5003u);
  EXPECT_EQ(d.stats().counter_resets, 1u);
  EXPECT_TRUE(out.dropped.empty());
}

TEST(PacketDecoder, ReconnectDiscardsThePartialPacketAndTheGapBecomesADroppedRange) {
  const auto before = stream_of({make_frame(10, 3), make_frame(11, 3)}, kp::encoding::int32_centi_mm);
  const auto after = stream_of({make_frame(40, 3)}, kp::encoding::int32_centi_mm);
  kp::frame_decoder d;
  collector out;
  d.feed(std::span(before).first(before.size() - 5), out);  // unplugged mid-frame
  d.reconnected();
  d.feed(after, out);
  ASSERT_EQ(out.frames.size(), 2u);
  EXPECT_EQ(out.frames[1].counter, 40u);
  ASSERT_EQ(out.dropped.size(), 1u);
  EXPECT_EQ(out.dropped[0], (kp::dropped_range{11, 29}));
  EXPECT_EQ(d.stats().packets.bytes_discarded, before.size() / 2 - 5);
}

TEST(PacketDecoder, RepliesAndUnknownIdsInsideTheFrameStream) {
  std::vector<std::uint8_t> bytes;
  kp::append_frame(bytes, make_frame(1, 2), kp::encoding::int32_centi_mm);
  kp::append_ack(bytes, 9, kp::msg_id::start);
  kp::append_packet(bytes, static_cast<kp::msg_id>(0x77), 0, {});
  kp::append_frame(bytes, make_frame(2, 2), kp::encoding::int32_centi_mm);
  kp::frame_decoder d;
  collector out;
  d.feed(bytes, out);
  EXPECT_EQ(out.frames.size(), 2u);
  ASSERT_EQ(out.replies.size(), 1u);
  EXPECT_EQ(out.replies[0], kp::msg_id::ack);
  EXPECT_EQ(d.stats().packets.unknown_messages, 1u);
}

TEST(PacketDecoder, RandomFaultsAreAllCountedAndNoBadFrameGetsThrough) {
  std::mt19937_64 rng(2026);
  std::vector<frame> frames;
  for (std::uint64_t c = 0; c < 2000; ++c) frames.push_back(make_frame(c, 11));
  std::vector<std::uint8_t> bytes;
  std::uint64_t garbage = 0, flips = 0, drops = 0;
  std::vector<std::uint8_t> packet;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const bool fault_ok = i > 0 && i + 1 < frames.size();
    const auto roll = rng() % 100;
    if (fault_ok && roll < 5) {  // garbage without the first sync byte
      const auto n = 1 + rng() % 40;
      for (std::uint64_t k = 0; k < n; ++k) {
        std::uint8_t b = static_cast<std::uint8_t>(rng());
        if (b == kp::k_sync0) b = 0;
        bytes.push_back(b);
      }
      garbage += n;
    }
    if (fault_ok && roll >= 5 && roll < 8) {
      ++drops;
      continue;
    }
    packet.clear();
    kp::append_frame(packet, frames[i], kp::encoding::int24_centi_mm);
    if (fault_ok && roll >= 8 && roll < 12) {
      const std::size_t bit = kp::k_header_size * 8 + rng() % ((packet.size() - kp::k_header_size) * 8);
      packet[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
      ++flips;
    }
    bytes.insert(bytes.end(), packet.begin(), packet.end());
  }
  kp::frame_decoder d;
  collector out;
  for (std::size_t pos = 0; pos < bytes.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 97, bytes.size() - pos);
    d.feed(std::span(bytes).subspan(pos, n), out);
    pos += n;
  }
  const auto s = d.stats();
  EXPECT_EQ(s.packets.bytes_skipped, garbage);
  EXPECT_EQ(s.packets.crc_failures, flips);
  EXPECT_EQ(s.frames_dropped, flips + drops);
  EXPECT_EQ(out.frames.size(), frames.size() - flips - drops);
  for (const frame& f : out.frames) expect_same(f, frames[f.counter]);
  EXPECT_GT(flips, 20u);
  EXPECT_GT(drops, 20u);
}
