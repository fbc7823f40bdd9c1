// The stream decoder's validation: framing, limits, CRC, body fields, session rules. Every case
// is also decoded byte by byte and split at every position (test::decode_every_way).
#include <gtest/gtest.h>

#include <cmath>

#include "knotstream/protocol/body_parser.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

using test::hex;

const decoder_options k_raw{.expect_preamble = false, .validate_session = false};
const decoder_options k_session{.expect_preamble = false, .validate_session = true};

std::vector<std::uint8_t> rec(const message& m, std::uint16_t flags = 0) {
  auto r = encode_record(m, flags);
  EXPECT_TRUE(r.ok()) << r.err().describe();
  return r.ok() ? *r : std::vector<std::uint8_t>{};
}

std::vector<std::uint8_t> raw(std::uint16_t type, const std::vector<std::uint8_t>& body, std::uint16_t flags = 0) {
  std::vector<std::uint8_t> out;
  EXPECT_TRUE(encode_raw(type, flags, body, out).ok());
  return out;
}

session_id sid(std::uint8_t v) {
  session_id s{};
  s.fill(v);
  return s;
}

descriptor desc(std::uint64_t seq, std::uint32_t epoch = 1, session_id s = sid(1), std::uint16_t channels = 2) {
  descriptor d;
  d.seq = seq;
  d.session = s;
  d.epoch = epoch;
  d.rate_hz = 100;
  d.error_bound_mm = 0.5;
  for (std::uint16_t c = 0; c < channels; ++c) d.labels.push_back("m" + std::to_string(c));
  return d;
}

std::vector<std::uint8_t> stream_of(std::initializer_list<message> ms) {
  std::vector<std::uint8_t> out;
  for (const auto& m : ms) {
    auto r = rec(m);
    out.insert(out.end(), r.begin(), r.end());
  }
  return out;
}

std::string failure_text(const test::decoded& d) { return d.failure ? d.failure->message : std::string("(none)"); }

TEST(StreamDecoder, RejectsBadMagicAndFramingVersion) {
  auto bad_magic = test::decode_every_way(hex("4b 4e 53 55 01 00 00 00"));
  ASSERT_TRUE(bad_magic.failure);
  EXPECT_EQ(bad_magic.failure->offset, 0u);
  auto bad_version = test::decode_every_way(hex("4b 4e 53 54 02 00 00 00"));
  ASSERT_TRUE(bad_version.failure);
  EXPECT_EQ(bad_version.failure->offset, 4u);
  // Reserved preamble bytes are ignored.
  auto reserved = test::decode_every_way(hex("4b 4e 53 54 01 00 ff ff"));
  EXPECT_FALSE(reserved.failure);
}

TEST(StreamDecoder, OversizeLengthFailsAsSoonAsTheHeaderIsComplete) {
  // Header only (no body follows): the length alone must be rejected, before any allocation.
  auto r = test::decode_every_way(hex("11 00 00 00 01 00 00 01"), k_raw);  // 0x01000001 > 16 MiB
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.failure->offset, 4u);
  EXPECT_EQ(r.buffered, 8u);
  decoder_options small = k_raw;
  small.max_body_length = 64;
  auto s = test::decode_every_way(hex("11 00 00 00 41 00 00 00"), small);
  ASSERT_TRUE(s.failure);
  EXPECT_NE(s.failure->message.find("exceeds"), std::string::npos);
  // Exactly the limit is accepted (the record is then just incomplete).
  auto at = test::decode_every_way(hex("11 00 00 00 40 00 00 00"), small);
  EXPECT_FALSE(at.failure);
  EXPECT_EQ(at.buffered, 8u);
}

TEST(StreamDecoder, EveryByteFlipIsCaught) {
  const auto good = rec(knots{2, 1, 1, 101, bytes{1, 2, 3, 4}});
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (std::uint8_t bit : {std::uint8_t(0x01), std::uint8_t(0x80)}) {
      auto bad = good;
      bad[i] ^= bit;
      const auto r = test::decode_whole(bad, k_raw);
      // Either an error, or (length made longer) still waiting: never a record.
      EXPECT_TRUE(r.records.empty()) << "flip at " << i;
    }
  }
}

TEST(StreamDecoder, CrcMismatchIsAnErrorAtTheCrc) {
  auto bytes = rec(ping{1, 2});
  bytes.back() ^= 0xFF;
  const auto r = test::decode_every_way(bytes, k_raw);
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.failure->offset, bytes.size() - 4);
}

TEST(StreamDecoder, BodyTooShortOrTooLongIsMalformed) {
  auto short_ping = test::decode_every_way(raw(0x0006, hex("01 00 00 00 00 00 00 00 00 00 00")), k_raw);
  ASSERT_TRUE(short_ping.failure);
  EXPECT_NE(failure_text(short_ping).find("too short"), std::string::npos);
  auto long_ping = test::decode_every_way(
      raw(0x0006, hex("01 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 ee")), k_raw);
  ASSERT_TRUE(long_ping.failure);
  EXPECT_EQ(long_ping.failure->offset, 8u + 16u);
  EXPECT_TRUE(test::decode_every_way(raw(0x000B, hex("00")), k_raw).failure);  // STATS_REQUEST not empty
}

TEST(StreamDecoder, CountsAreCheckedAgainstTheBodyBeforeAllocating) {
  // DESCRIPTOR claiming 65535 channels in a body of a few bytes.
  std::vector<std::uint8_t> body(8 + 16 + 4, 0);
  auto f = hex("00 00 00 00 00 00 59 40 | 01 00 00 00 00 00 00 00 | 00 00 00 00 00 00 e0 3f | 01 | 00 | 00 | ff ff");
  body.insert(body.end(), f.begin(), f.end());
  auto r = test::decode_every_way(raw(0x0010, body), k_raw);
  ASSERT_TRUE(r.failure);
  EXPECT_NE(failure_text(r).find("channel count"), std::string::npos);
  // A blob length beyond the body.
  auto k = test::decode_every_way(
      raw(0x0011, hex("01 00 00 00 00 00 00 00 | 01 00 00 00 | 00 00 00 00 00 00 00 00 | 00 00 00 00 00 00 00 00 |"
                      "ff ff ff ff | 00")),
      k_raw);
  ASSERT_TRUE(k.failure);
  // STATS count beyond the limit, and beyond the body.
  EXPECT_TRUE(test::decode_every_way(raw(0x000C, hex("01 04")), k_raw).failure);
  EXPECT_TRUE(test::decode_every_way(raw(0x000C, hex("03 00 00")), k_raw).failure);
  // SUBSCRIBE pattern count beyond the body, and too many patterns.
  EXPECT_TRUE(test::decode_every_way(raw(0x0004, hex("01 05 00 00")), k_raw).failure);
  std::vector<std::uint8_t> many = hex("01 01 04");  // 1025 patterns
  many.resize(many.size() + 1025, 0);
  EXPECT_TRUE(test::decode_every_way(raw(0x0004, many), k_raw).failure);
  // INDEX count inconsistent with the body.
  EXPECT_TRUE(test::decode_every_way(raw(0x0020, hex("02 00 00 00")), k_raw).failure);
}

TEST(StreamDecoder, FieldValuesAreValidated) {
  // HEARTBEAT reply = 2 is not a boolean.
  EXPECT_TRUE(test::decode_every_way(raw(0x0008, hex("01 00 00 00 00 00 00 00 02")), k_raw).failure);
  // SUBSCRIBE delivery class 3 is unknown.
  EXPECT_TRUE(test::decode_every_way(raw(0x0004, hex("03 00 00")), k_raw).failure);
  // SKIP with an empty range.
  EXPECT_TRUE(test::decode_every_way(
                  raw(0x0015, hex("05 00 00 00 00 00 00 00 05 00 00 00 00 00 00 00 01")), k_raw)
                  .failure);
  // ERROR text longer than 1024 bytes.
  std::vector<std::uint8_t> err = hex("01 00 01 04");
  err.resize(err.size() + 1025, 'x');
  EXPECT_TRUE(test::decode_every_way(raw(0x0009, err), k_raw).failure);
  // The encoder refuses the same things.
  EXPECT_FALSE(encode_record(skip{5, 5, skip_reason::expired}).ok());
  EXPECT_FALSE(encode_record(hello{1, 1, 0, role::viewer, "x", {}, bytes(5)}).ok());
  EXPECT_FALSE(encode_record(descriptor{}).ok());  // rate 0
  EXPECT_FALSE(encode_record(stats{{{"x", std::nan("")}}}).ok());
  EXPECT_FALSE(encode_record(unknown_record{0x0011, {}}).ok());
}

TEST(StreamDecoder, UnknownTypesAreSkippedByLengthAndReservedFlagsIgnored) {
  auto bytes = test::concat({raw(0x4242, hex("01 02 03 04 05"), 0x8000), rec(ping{7, 8}, 0xFFFE)});
  auto r = test::decode_every_way(bytes, k_raw);
  ASSERT_FALSE(r.failure) << r.failure->describe();
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_TRUE(r.records[0].body == message(unknown_record{0x4242, hex("01 02 03 04 05")}));
  EXPECT_TRUE(r.records[1].body == message(ping{7, 8}));
  EXPECT_EQ(r.records[1].flags, 0xFFFE);
}

TEST(StreamDecoder, BytesAfterAnErrorCountTheSameUnderEverySplit) {
  // Found by the fuzzer: an oversize header followed by more bytes.
  auto bytes = test::concat({hex("cf cf cf cf cf cf cf cf"), std::vector<std::uint8_t>(40, 0x11)});
  const auto r = test::decode_every_way(bytes, k_raw);
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.buffered, bytes.size());
}

TEST(StreamDecoder, ErrorsAreStickyAndPartialTailsAreBuffered) {
  record_decoder d(k_raw);
  std::vector<record> out;
  auto good = rec(ping{1, 2});
  auto res = d.feed(std::span(good).first(10), out);
  EXPECT_EQ(res.status, decode_status::need_more);
  EXPECT_EQ(d.buffered(), 10u);
  res = d.feed(std::span(good).subspan(10), out);
  EXPECT_EQ(res.records, 1u);
  EXPECT_EQ(d.buffered(), 0u);
  auto bad = good;
  bad[9] ^= 1;
  res = d.feed(bad, out);
  EXPECT_EQ(res.status, decode_status::error);
  res = d.feed(good, out);
  EXPECT_EQ(res.status, decode_status::error);
  EXPECT_EQ(res.records, 0u);
  EXPECT_EQ(out.size(), 1u);
}

TEST(SessionRules, SequenceNumbersMustBeContiguousOrSkipped) {
  auto ok = test::decode_every_way(
      stream_of({desc(10), knots{11, 1, 0, 5, {}}, skip{12, 20, skip_reason::live_policy}, skip{20, 21, skip_reason::expired},
                 knots{21, 1, 5, 9, {}}}),
      k_session);
  EXPECT_FALSE(ok.failure) << failure_text(ok);
  EXPECT_EQ(ok.records.size(), 5u);

  auto hole = test::decode_every_way(stream_of({desc(10), knots{12, 1, 0, 5, {}}}), k_session);
  ASSERT_TRUE(hole.failure);
  EXPECT_NE(failure_text(hole).find("without a SKIP"), std::string::npos);
  EXPECT_EQ(hole.records.size(), 1u);

  auto back = test::decode_every_way(stream_of({desc(10), knots{10, 1, 0, 5, {}}}), k_session);
  ASSERT_TRUE(back.failure);
  EXPECT_NE(failure_text(back).find("does not increase"), std::string::npos);

  auto wrong_skip = test::decode_every_way(
      stream_of({desc(10), skip{12, 20, skip_reason::live_policy}}), k_session);
  EXPECT_TRUE(wrong_skip.failure);
  // A SKIP that does not reach the next record's seq does not excuse the hole.
  auto short_skip = test::decode_every_way(
      stream_of({desc(10), skip{11, 15, skip_reason::live_policy}, knots{16, 1, 0, 1, {}}}), k_session);
  EXPECT_TRUE(short_skip.failure);
}

TEST(SessionRules, EpochsAndDescriptors) {
  auto before = test::decode_every_way(stream_of({knots{1, 1, 0, 5, {}}}), k_session);
  ASSERT_TRUE(before.failure);
  EXPECT_NE(failure_text(before).find("DESCRIPTOR first"), std::string::npos);
  // TIME and DROP need no descriptor.
  EXPECT_FALSE(test::decode_every_way(stream_of({time_sync{1, 0, 0, 0, 0, 0}, drop{2, 1, 2, drop_reason::device_reported}}),
                                      k_session)
                   .failure);
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1), knots{2, 2, 0, 5, {}}}), k_session).failure);
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1), sync{2, 0, 0, {}}}), k_session).failure);
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1, 3), desc(2, 2)}), k_session).failure);
  EXPECT_FALSE(test::decode_every_way(stream_of({desc(1, 3), desc(2, 3), desc(3, 4), knots{4, 4, 0, 1, {}}}), k_session)
                   .failure);
  // GAP channel within the channel count.
  EXPECT_FALSE(test::decode_every_way(stream_of({desc(1), gap{2, 1, 1, 0, 5}}), k_session).failure);
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1), gap{2, 1, 2, 0, 5}}), k_session).failure);
  // KNOTS frame ranges do not go back within an epoch, but may restart with a new one.
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1), knots{2, 1, 10, 20, {}}, knots{3, 1, 19, 25, {}}}), k_session)
                  .failure);
  EXPECT_FALSE(test::decode_every_way(
                   stream_of({desc(1), knots{2, 1, 10, 20, {}}, desc(3, 2), knots{4, 2, 0, 25, {}}}), k_session)
                   .failure);
  // A new session restarts the sequence.
  EXPECT_FALSE(test::decode_every_way(stream_of({desc(100), knots{101, 1, 0, 5, {}}, desc(3, 1, sid(2)), knots{4, 1, 0, 1, {}}}),
                                      k_session)
                   .failure);
  // Nothing of the session after END.
  EXPECT_TRUE(test::decode_every_way(stream_of({desc(1), end{2, end_reason::shutdown, 0, 0, 0, 0}, knots{3, 1, 0, 1, {}}}),
                                     k_session)
                  .failure);
}

TEST(SessionRules, ValidatorStateCarriesAcrossConnections) {
  // First connection ends after seq 11; the second resumes with seq 12 and needs the epoch.
  record_decoder first(k_session);
  std::vector<record> out;
  auto a = stream_of({desc(10), knots{11, 1, 0, 5, {}}});
  ASSERT_EQ(first.feed(a, out).status, decode_status::need_more);
  record_decoder second(k_session);
  second.set_validator(first.validator());
  auto b = stream_of({knots{12, 1, 5, 6, {}}});
  EXPECT_EQ(second.feed(b, out).status, decode_status::need_more);
  EXPECT_EQ(second.validator().last_seq(), 12u);
  record_decoder fresh(k_session);
  EXPECT_EQ(fresh.feed(b, out).status, decode_status::error);
}

}  // namespace
}  // namespace knotstream::protocol
