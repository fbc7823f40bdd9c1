// Version 2 on real recordings (docs/protocol.md §9): the session pipeline's records of a corpus
// recording, written to a version 2 file by `knotstream compress`'s path and read back, and sent
// as version 2 wire records as knotstreamd sends them, decode to every sample of the source within
// the bound, with its gaps exactly where the source has them.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/step_state.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/session_check.hpp"

namespace knotstream::protocol {
namespace {

constexpr double k_bound_mm = 5.0;  // `knotstream compress --err 0.5cm`

session::source_identity identity_of(const trajectory& t) {
  auto id = session::source_identity::of(t);
  id.device_model = "file";
  id.device_serial = "corpus";
  return id;
}

session::pipeline_config config() {
  session::pipeline_config pc;
  pc.error_bound_mm = k_bound_mm;
  pc.time_interval = pc.sync_interval;
  return pc;
}

std::vector<record> read_file(const std::vector<std::uint8_t>& file, std::uint16_t version) {
  recording_reader reader;
  std::vector<record> out;
  (void)reader.feed(file, out);
  EXPECT_FALSE(reader.failure()) << reader.failure()->describe();
  EXPECT_EQ(reader.discarded_bytes(), 0u);
  EXPECT_EQ(reader.version(), version);
  return out;
}

// Every (channel, session frame) a GAP record covers.
std::set<std::pair<std::uint16_t, std::uint64_t>> gap_samples(const std::vector<record>& records) {
  std::set<std::pair<std::uint16_t, std::uint64_t>> out;
  for (const auto& r : records) {
    if (const auto* g = std::get_if<gap>(&r.body)) {
      for (std::uint64_t f = g->frame_begin; f < g->frame_end; ++f) {
        EXPECT_TRUE(out.emplace(g->channel, f).second) << "two GAPs cover channel " << g->channel << " frame " << f;
      }
    }
  }
  return out;
}

// The records decode to every valid sample of `t` within the bound, and their GAPs cover exactly
// the samples the source does not have.
void expect_source(const std::vector<record>& records, const trajectory& t) {
  const auto d = test::decode_session(records);
  ASSERT_TRUE(d.ended) << d.error;
  std::size_t valid = 0;
  std::set<std::pair<std::uint16_t, std::uint64_t>> missing;
  for (std::size_t f = 0; f < t.frames; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) {
      if (t.is_valid(f, m)) ++valid;
      else missing.emplace(static_cast<std::uint16_t>(m), d.first_frame + f);
    }
  }
  EXPECT_EQ(test::expect_matches(d, t, k_bound_mm), valid) << "every valid sample of the source";
  EXPECT_EQ(gap_samples(records), missing);
}

trajectory load(const char* name) {
  auto t = formats::load_recording(test::corpus_dir() / name);
  EXPECT_TRUE(t.ok()) << t.err().describe();
  return t.ok() ? std::move(*t) : trajectory{};
}

class CorpusV2 : public testing::TestWithParam<const char*> {};

// BTS.c3d: 22 markers at 100 Hz, half its samples missing in long gaps; BKINtechnologies.c3d:
// 1000 Hz.
INSTANTIATE_TEST_SUITE_P(Recordings, CorpusV2, testing::Values("BTS.c3d", "BKINtechnologies.c3d"),
                         [](const auto& info) {
                           std::string n = info.param;
                           return n.substr(0, n.find('.'));
                         });

TEST_P(CorpusV2, FileDecodesToTheSourceWithItsGaps) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto t = load(GetParam());
  ASSERT_GT(t.frames, 0u);
  auto v2 = session::compress_to_recording(t, config(), identity_of(t));
  ASSERT_TRUE(v2.ok()) << v2.err().describe();
  auto v1 = session::compress_to_recording(t, config(), identity_of(t), recording_options{.version = 1});
  ASSERT_TRUE(v1.ok()) << v1.err().describe();
  const auto records = read_file(v2->bytes, 2);
  const auto expected = read_file(v1->bytes, 1);

  // The same session as version 1 (what knotstreamd spools), but for the SYNCs written bare.
  ASSERT_EQ(records.size(), expected.size());
  std::size_t bare = 0, gaps = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    EXPECT_TRUE(test::same_record_or_bare(records[i], expected[i])) << "record " << i;
    if (const auto* y = std::get_if<sync>(&records[i].body); y && y->state.empty()) ++bare;
    if (std::holds_alternative<gap>(records[i].body)) ++gaps;
  }
  EXPECT_GT(bare, 0u);
  EXPECT_EQ(gaps, v2->counters.gaps);
  EXPECT_LT(v2->bytes.size(), v1->bytes.size());
  expect_source(records, t);
}

TEST_P(CorpusV2, WireRecordsDecodeToTheSourceWithItsGaps) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto t = load(GetParam());
  ASSERT_GT(t.frames, 0u);
  auto pipeline = session::session_pipeline::create(config(), identity_of(t));
  ASSERT_TRUE(pipeline.ok()) << pipeline.err().message;
  std::vector<session::logged_record> logged;
  for (std::size_t i = 0; i < t.frames; ++i) {
    frame f = t.frame_at(i);
    f.counter = i;
    f.device_time_us = static_cast<std::uint64_t>(double(i) * 1e6 / t.rate_hz);
    pipeline->push(f, 0, logged);
  }
  pipeline->finish(end_reason::source_ended, logged);

  // What knotstreamd sends a version 2 client that joined at the start: each record's version 2
  // bytes, a SYNC bare while the client is in step but at the session's seek points.
  std::vector<std::uint8_t> wire;
  step_state step;
  std::size_t bare = 0;
  for (const auto& r : logged) {
    ASSERT_TRUE(r.compact);
    const session::shared_bytes* b = &r.compact;
    if (r.kind == session::record_kind::descriptor) step.on_descriptor(true);
    if (r.kind == session::record_kind::sync) {
      if (step.sync_may_be_bare(r.seek_point)) {
        ASSERT_TRUE(r.compact_bare);
        b = &r.compact_bare;
        ++bare;
      }
      step.on_sync(b == &r.compact);
    }
    wire.insert(wire.end(), (*b)->begin(), (*b)->end());
  }
  EXPECT_GT(bare, 0u);

  // A client's decoder after a version 2 WELCOME, fed in pieces of a read's size.
  record_decoder dec(decoder_options{.expect_preamble = false, .validate_session = true});
  dec.set_record_version(2);
  std::vector<record> records;
  for (std::size_t at = 0; at < wire.size(); at += 4096) {
    const auto fed = dec.feed(std::span(wire).subspan(at, std::min<std::size_t>(4096, wire.size() - at)), records);
    ASSERT_FALSE(fed.failure) << fed.failure->describe();
  }
  EXPECT_EQ(dec.buffered(), 0u);
  ASSERT_EQ(records.size(), logged.size());
  expect_source(records, t);
}

// The pipeline makes each form asked for, and only those: the same record in each.
TEST(CorpusV2, PipelineMakesTheFormsAskedForOfTheSameRecords) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto t = load("BTS.c3d");
  ASSERT_GT(t.frames, 0u);
  const auto run = [&](session::record_forms forms) {
    auto pc = config();
    pc.forms = forms;
    auto p = session::session_pipeline::create(pc, identity_of(t));
    EXPECT_TRUE(p.ok());
    std::vector<session::logged_record> out;
    for (std::size_t i = 0; i < t.frames; ++i) p->push(t.frame_at(i), 0, out);
    p->finish(end_reason::source_ended, out);
    return std::pair{std::move(out), p->counters()};
  };
  const auto [all, all_counters] = run({.version1 = true, .version2 = true, .message = true});
  const auto [v1, v1_counters] = run({.version1 = true, .version2 = false, .message = false});
  const auto [msg, msg_counters] = run({.version1 = false, .version2 = false, .message = true});
  ASSERT_EQ(v1.size(), all.size());
  ASSERT_EQ(msg.size(), all.size());
  EXPECT_EQ(all_counters.records, all.size());
  EXPECT_EQ(v1_counters.record_bytes, all_counters.record_bytes);
  EXPECT_EQ(msg_counters.record_bytes, 0u) << "no version 1 bytes made";
  EXPECT_EQ(msg_counters.payload_bytes, all_counters.payload_bytes);
  record_decoder wire2(decoder_options{.expect_preamble = false, .validate_session = false});
  wire2.set_record_version(2);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const auto& r = all[i];
    ASSERT_TRUE(r.bytes && r.compact && r.message);
    EXPECT_EQ(r.compact_bare != nullptr, r.kind == session::record_kind::sync);
    EXPECT_EQ(*r.bytes, *encode_record(*r.message));
    std::vector<record> back;
    (void)wire2.feed(*r.compact, back);
    ASSERT_EQ(back.size(), 1u);
    EXPECT_TRUE(back[0].body == *r.message) << "record " << i;
    EXPECT_TRUE(v1[i].bytes && !v1[i].compact && !v1[i].compact_bare && !v1[i].message);
    EXPECT_EQ(*v1[i].bytes, *r.bytes);
    EXPECT_TRUE(!msg[i].bytes && !msg[i].compact && msg[i].message);
    EXPECT_TRUE(*msg[i].message == *r.message);
    EXPECT_EQ(msg[i].seek_point, r.seek_point);
  }
}

}  // namespace
}  // namespace knotstream::protocol
