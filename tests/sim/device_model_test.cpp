// The emulator's pure core: commands, frames from the recording, and seeded faults — checked
// through the driver's own decoder fed the emulator's bytes in every chunking.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "knotstream/formats/load.hpp"
#include "knotstream/packets/link_budget.hpp"
#include "knotstream/packets/frame_decoder.hpp"
#include "knotstream/sim/device_model.hpp"
#include "knotstream/test/corpus.hpp"

namespace kp = knotstream::packets;
namespace ks = knotstream::sim;
using knotstream::frame;
using knotstream::marker_status;

namespace {

knotstream::trajectory bundled() {
  auto t = knotstream::formats::load_recording(knotstream::test::bundled_recording());
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.err().describe());
  return t.ok() ? std::move(t).value() : knotstream::trajectory{};
}

struct collector : kp::stream_handler {
  std::vector<frame> frames;
  std::vector<kp::dropped_range> dropped;
  std::vector<kp::packet> replies;
  std::vector<std::vector<std::uint8_t>> reply_payloads;
  void on_frame(frame& f) override { frames.push_back(f); }
  void on_dropped(const kp::dropped_range& r) override { dropped.push_back(r); }
  void on_reply(const kp::packet& p) override {
    reply_payloads.emplace_back(p.payload.begin(), p.payload.end());
    replies.push_back(kp::packet{p.id, p.seq, {}});
  }
};

/// Send one command, return the decoded reply stream.
collector command(ks::device_model& dev, kp::msg_id id, std::uint8_t seq, std::uint16_t arg = 0) {
  std::vector<std::uint8_t> cmd, out;
  if (id == kp::msg_id::set_rate) {
    kp::append_set_rate(cmd, seq, arg);
  } else {
    kp::append_command(cmd, id, seq);
  }
  dev.receive(cmd, 0, out);
  collector c;
  kp::frame_decoder d;
  d.feed(out, c);
  return c;
}

/// The position a receiver must get for recording sample (f, m) in encoding e.
void expect_frame_matches(const frame& got, const knotstream::trajectory& rec, std::size_t f, kp::encoding e,
                          const std::set<std::uint16_t>& occluded = {}, int low_quality = -1) {
  ASSERT_EQ(got.marker_count(), rec.marker_count());
  for (std::size_t m = 0; m < rec.marker_count(); ++m) {
    const bool visible = rec.is_valid(f, m) && occluded.count(static_cast<std::uint16_t>(m)) == 0;
    const marker_status want = !visible ? marker_status::occluded
                               : static_cast<int>(m) == low_quality ? marker_status::low_quality
                                                                    : marker_status::visible;
    ASSERT_EQ(got.status[m], want) << "frame " << f << " marker " << m;
    if (!visible) continue;
    const auto p = rec.at(f, m);
    EXPECT_EQ(got.positions_mm[m].x, *kp::representable(p.x, e));
    EXPECT_EQ(got.positions_mm[m].y, *kp::representable(p.y, e));
    EXPECT_EQ(got.positions_mm[m].z, *kp::representable(p.z, e));
  }
}

/// Run the model for `frames` frames and return every byte it emitted.
std::vector<std::uint8_t> stream_bytes(ks::device_model& dev, std::size_t frames) {
  std::vector<std::uint8_t> out;
  command(dev, kp::msg_id::start, 1);
  for (std::size_t i = 0; i < frames && dev.streaming(); ++i) dev.emit_next(out);
  return out;
}

}  // namespace

TEST(DeviceModel, AnswersIdentifyWithTheRecordingsLabels) {
  const auto rec = bundled();
  ks::device_config cfg;
  cfg.serial = "SN-7";
  ks::device_model dev(rec, cfg, {});
  auto c = command(dev, kp::msg_id::identify, 42);
  ASSERT_EQ(c.replies.size(), 1u);
  EXPECT_EQ(c.replies[0].id, kp::msg_id::identify_reply);
  EXPECT_EQ(c.replies[0].seq, 42);
  auto id = kp::parse_identify_reply(c.reply_payloads[0]);
  ASSERT_TRUE(id.ok());
  EXPECT_EQ(id->serial, "SN-7");
  EXPECT_EQ(id->rate_hz, 240);  // Capture0002 is 240 Hz
  EXPECT_EQ(id->labels.size(), 18u);
  EXPECT_EQ(id->labels, rec.labels);
}

TEST(DeviceModel, StartStopSetRateAndStatus) {
  ks::device_model dev(bundled(), {}, {});
  EXPECT_FALSE(dev.streaming());
  auto c = command(dev, kp::msg_id::set_rate, 1, 1000);
  ASSERT_EQ(c.replies.size(), 1u);
  EXPECT_EQ(c.replies[0].id, kp::msg_id::ack);
  EXPECT_EQ(dev.rate_hz(), 1000);
  c = command(dev, kp::msg_id::set_rate, 2, 59);
  ASSERT_EQ(c.replies[0].id, kp::msg_id::error);
  EXPECT_EQ(kp::parse_error(c.reply_payloads[0])->code, kp::error_code::out_of_range);
  EXPECT_EQ(dev.rate_hz(), 1000);
  c = command(dev, kp::msg_id::start, 3);
  EXPECT_EQ(c.replies[0].id, kp::msg_id::ack);
  EXPECT_TRUE(dev.streaming());
  c = command(dev, kp::msg_id::start, 4);  // idempotent
  EXPECT_EQ(c.replies[0].id, kp::msg_id::ack);
  c = command(dev, kp::msg_id::status, 5);
  auto st = kp::parse_status_reply(c.reply_payloads[0]);
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st->streaming);
  EXPECT_EQ(st->rate_hz, 1000);
  c = command(dev, kp::msg_id::stop, 6);
  EXPECT_EQ(c.replies[0].id, kp::msg_id::ack);
  EXPECT_FALSE(dev.streaming());
  c = command(dev, kp::msg_id::ack, 7);  // not a command
  EXPECT_EQ(kp::parse_error(c.reply_payloads[0])->code, kp::error_code::unknown_command);
}

TEST(DeviceModel, RefusesARateTheLinkCannotCarry) {
  ks::device_config cfg;
  cfg.link_baud = 921'600;  // 18 markers int32: fits 240 Hz, not 500 Hz
  ks::device_model dev(bundled(), cfg, {});
  auto c = command(dev, kp::msg_id::set_rate, 1, 500);
  ASSERT_EQ(c.replies[0].id, kp::msg_id::error);
  auto e = kp::parse_error(c.reply_payloads[0]);
  EXPECT_EQ(e->code, kp::error_code::link_capacity);
  EXPECT_NE(e->text.find("921600 baud"), std::string::npos);
  EXPECT_EQ(command(dev, kp::msg_id::set_rate, 2, 240).replies[0].id, kp::msg_id::ack);
}

TEST(DeviceModel, DecoderYieldsExactlyTheRecordingInEveryChunking) {
  const auto rec = bundled();
  for (auto e : {kp::encoding::int32_centi_mm, kp::encoding::int24_centi_mm, kp::encoding::float32_mm}) {
    SCOPED_TRACE(kp::encoding_name(e));
    ks::device_config cfg;
    cfg.frame_encoding = e;
    cfg.loop = false;
    ks::device_model dev(rec, cfg, {});
    const auto bytes = stream_bytes(dev, rec.frames + 10);
    EXPECT_FALSE(dev.streaming());  // stopped at the end of the recording
    std::mt19937 rng(3);
    for (int mode = 0; mode < 3; ++mode) {
      kp::frame_decoder d;
      collector c;
      for (std::size_t pos = 0; pos < bytes.size();) {
        std::size_t n = mode == 0 ? 1 : mode == 1 ? 1 + rng() % 700 : 1 + rng() % 7;
        n = std::min(n, bytes.size() - pos);
        d.feed(std::span(bytes).subspan(pos, n), c);
        pos += n;
      }
      ASSERT_EQ(c.frames.size(), rec.frames) << "mode " << mode;  // the ack of start is a reply
      for (std::size_t f = 0; f < rec.frames; ++f) {
        EXPECT_EQ(c.frames[f].counter, f);
        expect_frame_matches(c.frames[f], rec, f, e);
      }
      EXPECT_TRUE(c.dropped.empty());
      EXPECT_EQ(d.stats().packets.bytes_skipped, 0u);
    }
  }
}

// --no-loop: after the last frame the device streams nothing more; a start (a driver restarting
// the silent stream) is refused, a stop and a start too, and the status says it is not streaming.
TEST(DeviceModel, ANonLoopingRecordingRefusesStartAfterItsEnd) {
  const auto rec = bundled();
  ks::device_config cfg;
  cfg.loop = false;
  ks::device_model dev(rec, cfg, {});
  (void)stream_bytes(dev, rec.frames + 10);
  EXPECT_FALSE(dev.streaming());
  EXPECT_TRUE(dev.ended());
  EXPECT_EQ(dev.counters().frames_sent, rec.frames);
  for (std::uint8_t seq : {2, 4}) {
    auto c = command(dev, kp::msg_id::start, seq);
    ASSERT_EQ(c.replies.size(), 1u);
    ASSERT_EQ(c.replies[0].id, kp::msg_id::error);
    auto e = kp::parse_error(c.reply_payloads[0]);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e->code, kp::error_code::not_ready);
    EXPECT_EQ(e->text, "the recording ended after " + std::to_string(rec.frames) +
                           " frames and does not loop: nothing more to stream");
    EXPECT_FALSE(dev.streaming());
    EXPECT_EQ(command(dev, kp::msg_id::stop, static_cast<std::uint8_t>(seq + 1)).replies[0].id, kp::msg_id::ack);
  }
  auto st = command(dev, kp::msg_id::status, 9);
  ASSERT_EQ(st.replies[0].id, kp::msg_id::status_reply);
  auto s = kp::parse_status_reply(st.reply_payloads[0]);
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->streaming);
  EXPECT_EQ(dev.counters().frames_sent, rec.frames);
  EXPECT_EQ(dev.counters().frames_generated, rec.frames);
}

TEST(DeviceModel, EveryInjectedFaultIsCountedAndNoBadFrameGetsThrough) {
  const auto rec = bundled();
  ks::fault_config faults;
  faults.seed = 99;
  faults.garbage = 0.05;
  faults.bitflip = 0.04;
  faults.drop = 0.03;
  faults.occlusion = 0.01;
  faults.occlusion_frames = 15;
  faults.low_quality = 0.05;
  ks::device_config cfg;
  cfg.counter_start = 0xFFFF'FF00u;  // cross the 32-bit wrap on the way
  ks::device_model dev(rec, cfg, faults);
  const std::size_t total = 3 * rec.frames;  // loops the recording
  auto bytes = stream_bytes(dev, total);
  // One clean frame at the end, so that trailing losses are revealed.
  const auto& cnt = dev.counters();
  ASSERT_GT(cnt.bitflips, 20u);
  ASSERT_GT(cnt.drops, 20u);
  ASSERT_GT(cnt.garbage_bytes, 500u);
  ASSERT_GT(cnt.occlusion_bursts, 5u);
  ASSERT_GT(cnt.low_quality, 20u);

  kp::frame_decoder d;
  collector c;
  std::mt19937 rng(5);
  for (std::size_t pos = 0; pos < bytes.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 300, bytes.size() - pos);
    d.feed(std::span(bytes).subspan(pos, n), c);
    pos += n;
  }
  const auto s = d.stats();
  EXPECT_EQ(s.packets.bytes_skipped, cnt.garbage_bytes);
  EXPECT_EQ(s.packets.crc_failures, cnt.bitflips);
  EXPECT_EQ(s.counter_wraps, 1u);
  // Every missing counter, except losses after the last frame received, is a dropped range.
  std::vector<std::uint64_t> reported;
  for (const auto& r : c.dropped)
    for (std::uint64_t k = 0; k < r.count; ++k) reported.push_back(r.first + k);
  std::vector<std::uint64_t> want;
  for (std::uint64_t m : dev.missing())
    if (m < c.frames.back().counter) want.push_back(m);
  EXPECT_EQ(reported, want);
  EXPECT_EQ(c.frames.size() + want.size(), c.frames.back().counter - c.frames.front().counter + 1);

  // Occlusion bursts: which markers each frame hides, from the fault log.
  std::map<std::uint64_t, std::set<std::uint16_t>> hidden;
  std::map<std::uint64_t, int> flagged;
  for (const auto& f : dev.faults()) {
    if (f.kind == ks::fault_kind::occlusion)
      for (std::uint64_t k = 0; k < f.detail; ++k) hidden[f.counter + k].insert(f.markers.begin(), f.markers.end());
    if (f.kind == ks::fault_kind::low_quality) flagged[f.counter] = f.markers.at(0);
  }
  std::size_t low_quality_seen = 0;
  for (const frame& f : c.frames) {
    const std::uint64_t index = f.counter - cfg.counter_start;
    expect_frame_matches(f, rec, static_cast<std::size_t>(index % rec.frames), cfg.frame_encoding,
                         hidden.count(f.counter) ? hidden[f.counter] : std::set<std::uint16_t>{},
                         flagged.count(f.counter) ? flagged[f.counter] : -1);
    for (auto st : f.status) low_quality_seen += st == marker_status::low_quality;
  }
  EXPECT_GT(low_quality_seen, 20u);
}

TEST(DeviceModel, FaultsDependOnlyOnTheSeed) {
  const auto rec = bundled();
  ks::fault_config faults;
  faults.seed = 7;
  faults.drop = 0.1;
  faults.bitflip = 0.1;
  faults.stall = 0.01;
  ks::device_model a(rec, {}, faults), b(rec, {}, faults);
  EXPECT_EQ(stream_bytes(a, 500), stream_bytes(b, 500));
  faults.seed = 8;
  ks::device_model other(rec, {}, faults);
  stream_bytes(other, 500);
  EXPECT_NE(a.missing(), other.missing());
  EXPECT_GT(a.counters().stalls, 0u);
  // No fault before fault_after (default 10) frames.
  for (const auto& f : a.faults()) EXPECT_GE(f.counter, 10u);
}

TEST(DeviceModel, DisconnectLosesTheFramesWhileUnplugged) {
  ks::fault_config faults;
  faults.disconnect_every_s = 1.0;
  faults.disconnect_ms = 250;
  faults.fault_after = 0;
  ks::device_config cfg;
  cfg.rate_hz = 100;
  ks::device_model dev(bundled(), cfg, faults);
  std::vector<std::uint8_t> out;
  command(dev, kp::msg_id::start, 1);
  int disconnects = 0;
  for (int i = 0; i < 300; ++i) {
    const auto a = dev.emit_next(out);
    if (a.disconnect_ms) ++disconnects;
  }
  EXPECT_EQ(disconnects, 2);  // at 1 s and 2 s of streaming, 3 s sent
  EXPECT_EQ(dev.counters().frames_lost_unplugged, 2u * 25u);  // 250 ms at 100 Hz each
  EXPECT_EQ(dev.counters().frames_sent, 300u - 50u);
}

TEST(DeviceModel, WidenRepeatsTheRecordingsMarkersOneMetreApart) {
  const auto rec = bundled();
  const auto wide = ks::widen_recording(rec, 40);
  ASSERT_EQ(wide.marker_count(), 40u);
  ASSERT_EQ(wide.frames, rec.frames);
  EXPECT_EQ(wide.labels[0], rec.labels[0] + "_0");
  EXPECT_EQ(wide.labels[39], rec.labels[3] + "_2");
  for (std::size_t f = 0; f < rec.frames; f += 50) {
    EXPECT_EQ(wide.is_valid(f, 21), rec.is_valid(f, 3));
    if (rec.is_valid(f, 3)) {
      EXPECT_EQ(wide.at(f, 21).x, rec.at(f, 3).x + 1000.0);
      EXPECT_EQ(wide.at(f, 21).y, rec.at(f, 3).y);
    }
  }
}
