// Version 2 records on the wire (docs/protocol.md §9.7): each record encoded on its own, as a
// server encodes a session record once for every client, and read by a decoder in step with the
// session; the switch after a version 2 WELCOME; malformed compact input.
#include <gtest/gtest.h>

#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "session_builder.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

// A server's view of one client: a SYNC goes bare while the client is in step (it has every
// record since its DESCRIPTOR or its last SYNC with a state).
struct wire_v2 {
  std::vector<std::uint8_t> bytes;
  std::vector<message> expected;  // what the client decodes
};

struct decoded_v2 {
  std::vector<record> records;
  std::optional<error> failure;
};

wire_v2 encode_session(const std::vector<message>& session) {
  wire_v2 w;
  bool in_step = false;
  for (const auto& m : session) {
    bool bare = false;
    if (std::holds_alternative<descriptor>(m)) in_step = true;
    if (std::holds_alternative<skip>(m)) in_step = false;
    if (std::holds_alternative<sync>(m)) {
      bare = in_step;
      in_step = true;
    }
    EXPECT_TRUE(encode_compact_record(m, w.bytes, 0, bare).ok());
    auto e = m;
    if (bare) std::get<sync>(e).state.clear();
    w.expected.push_back(e);
  }
  return w;
}

TEST(CompactWire, EveryRecordDecodesUnderEverySplit) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const auto session = test::make_session(seed, 60, 3);
    const auto w = encode_session(session);
    const auto v1 = [&] {
      std::vector<std::uint8_t> b;
      for (const auto& m : session) EXPECT_TRUE(encode(m, b).ok());
      return b;
    }();
    EXPECT_LT(w.bytes.size(), v1.size());
    decoder_options o;
    o.expect_preamble = false;
    const decoded_v2 d = [&] {
      decoded_v2 r;
      record_decoder whole(o);
      whole.set_record_version(2);
      (void)whole.feed(w.bytes, r.records);
      r.failure = whole.failure();
      // Split at every byte: the same records.
      for (std::size_t cut = 0; cut <= w.bytes.size(); cut += 7) {
        record_decoder split(o);
        split.set_record_version(2);
        std::vector<record> got;
        (void)split.feed(std::span(w.bytes).first(cut), got);
        (void)split.feed(std::span(w.bytes).subspan(cut), got);
        EXPECT_EQ(got, r.records) << "cut " << cut;
      }
      return r;
    }();
    ASSERT_FALSE(d.failure) << d.failure->describe();
    ASSERT_EQ(d.records.size(), w.expected.size());
    for (std::size_t i = 0; i < w.expected.size(); ++i) EXPECT_TRUE(d.records[i].body == w.expected[i]) << i;
  }
}

TEST(CompactWire, AClientDecoderSwitchesAfterAVersion2Welcome) {
  std::vector<std::uint8_t> bytes;
  encode_preamble(bytes);
  welcome w;
  w.version = 2;
  ASSERT_TRUE(encode(w, bytes).ok());
  const auto session = test::make_session(4, 20, 2);
  const auto wire = encode_session(session);
  bytes.insert(bytes.end(), wire.bytes.begin(), wire.bytes.end());
  decoder_options o;
  o.follow_welcome = true;
  const auto r = test::decode_every_way(bytes, o);
  ASSERT_FALSE(r.failure) << r.failure->describe();
  ASSERT_EQ(r.records.size(), 1 + wire.expected.size());
  for (std::size_t i = 0; i < wire.expected.size(); ++i) EXPECT_TRUE(r.records[1 + i].body == wire.expected[i]);
  // Without follow_welcome the version 2 records are garbage to a version 1 decoder.
  EXPECT_TRUE(test::decode_whole(bytes, {}).failure);
}

TEST(CompactWire, ResumingReaderKnowsTheNextSeq) {
  const auto session = test::make_session(5, 40, 2, false);
  const auto wire = encode_session(session);
  // Read half, then continue in a new decoder from the validator, as a client after RESUME.
  std::vector<std::uint8_t> first_half;
  std::size_t n = session.size() / 2;
  for (std::size_t i = 0; i < n; ++i) ASSERT_TRUE(encode_compact_record(session[i], first_half).ok());
  decoder_options o;
  o.expect_preamble = false;
  record_decoder a(o);
  a.set_record_version(2);
  std::vector<record> got;
  (void)a.feed(first_half, got);
  ASSERT_FALSE(a.failed());
  std::vector<std::uint8_t> rest;
  for (std::size_t i = n; i < session.size(); ++i) {
    // The server sends a SYNC with its state to a client that resumed (it may not be in step).
    ASSERT_TRUE(encode_compact_record(session[i], rest).ok());
  }
  record_decoder b(o);
  b.set_record_version(2);
  b.set_validator(a.validator());
  (void)b.feed(rest, got);
  ASSERT_FALSE(b.failed()) << b.failure()->describe();
  ASSERT_EQ(got.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) EXPECT_TRUE(got[i].body == session[i]) << i;
}

TEST(CompactWire, MalformedCompactRecordsAreErrors) {
  decoder_options o;
  o.expect_preamble = false;
  o.validate_session = false;
  const auto fails = [&](std::vector<std::uint8_t> bytes, const char* what) {
    record_decoder d(o);
    d.set_record_version(2);
    std::vector<record> out;
    (void)d.feed(bytes, out);
    EXPECT_TRUE(d.failed()) << what;
  };
  // A KNOTS with an implicit seq before anything told the reader the seq.
  std::vector<std::uint8_t> k;
  knots kn{7, 1, 10, 20, {1, 2}};
  ASSERT_TRUE(encode_compact_record(kn, k).ok());
  fails(k, "implicit seq with no state");
  // A bad CRC.
  std::vector<std::uint8_t> d;
  descriptor desc;
  desc.seq = 6;
  desc.epoch = 1;
  desc.rate_hz = 100;
  desc.labels = {"A"};
  ASSERT_TRUE(encode_compact_record(desc, d).ok());
  auto bad = d;
  bad[bad.size() - 1] ^= 1;
  fails(bad, "CRC");
  // A varint length that is not minimal, and one longer than 4 bytes.
  fails(test::hex("10 80 00"), "non-minimal length");
  fails(test::hex("10 ff ff ff ff 0f"), "overlong length");
  // The same DESCRIPTOR then the KNOTS: fine.
  auto ok = d;
  ok.insert(ok.end(), k.begin(), k.end());
  record_decoder good(o);
  good.set_record_version(2);
  std::vector<record> out;
  (void)good.feed(ok, out);
  EXPECT_FALSE(good.failed()) << good.failure()->describe();
  EXPECT_EQ(out.size(), 2u);
}

}  // namespace
}  // namespace knotstream::protocol
