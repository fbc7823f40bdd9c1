// The channel table of a DESCRIPTOR (units = 2) and the PARAMETERS, ANALOG_SETUP and ANALOG
// records (docs/protocol.md §4.12.1, §4.21-4.23): version 1 and version 2 bodies, recordings,
// malformed bodies and the session rules.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>

#include "knotstream/protocol/body_parser.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/session_validator.hpp"
#include "session_builder.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

using namespace test;

// Equal, the stored numbers compared bit for bit (NaN payloads, -0).
std::vector<std::uint32_t> bits(const std::vector<float>& v) {
  std::vector<std::uint32_t> b;
  for (float f : v) b.push_back(std::bit_cast<std::uint32_t>(f));
  return b;
}
void expect_same(const message& got, const message& want) {
  EXPECT_TRUE(got == want) << to_string(type_of(want));
}

std::vector<std::uint8_t> v1_body(const message& m) {
  auto r = encode_record(m);
  EXPECT_TRUE(r.ok()) << r.err().describe();
  return std::vector<std::uint8_t>(r->begin() + k_header_size, r->end() - k_crc_size);
}

// The coding byte of a version 1 ANALOG body (after seq, frame_begin, frame_count, channel_count).
constexpr std::size_t k_v1_coding_at = 8 + 8 + 4 + 2;

TEST(AnalogRecords, VersionOneStreamRoundTripsUnderEverySplit) {
  const auto session = analog_session();
  std::vector<std::uint8_t> bytes;
  encode_preamble(bytes);
  for (const auto& m : session) {
    auto ok = encode(m, bytes);
    ASSERT_TRUE(ok.ok()) << to_string(type_of(m)) << ": " << ok.err().describe();
  }
  const auto d = test::decode_every_way(bytes);
  ASSERT_FALSE(d.failure) << d.failure->describe();
  ASSERT_EQ(d.records.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) expect_same(d.records[i].body, session[i]);
}

TEST(AnalogRecords, VersionTwoWireRecordsRoundTrip) {
  const auto session = analog_session();
  std::vector<std::uint8_t> bytes;
  for (const auto& m : session) {
    auto ok = encode_compact_record(m, bytes);
    ASSERT_TRUE(ok.ok()) << to_string(type_of(m)) << ": " << ok.err().describe();
  }
  decoder_options o;
  o.expect_preamble = false;
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    record_decoder dec(o);
    dec.set_record_version(2);
    std::vector<record> got;
    (void)dec.feed(std::span(bytes).first(cut), got);
    (void)dec.feed(std::span(bytes).subspan(cut), got);
    ASSERT_FALSE(dec.failure()) << dec.failure()->describe();
    ASSERT_EQ(got.size(), session.size());
    for (std::size_t i = 0; i < session.size(); ++i) expect_same(got[i].body, session[i]);
  }
}

TEST(AnalogRecords, VersionTwoBodiesLeaveTheSeqOutAndAdvanceTheState) {
  const auto session = analog_session();
  compact_state st;
  for (const auto& m : session) {
    std::vector<std::uint8_t> body;
    ASSERT_TRUE(encode_compact_body(m, st, {}, body).ok()) << to_string(type_of(m));
    const auto back = parse_compact_body(static_cast<std::uint16_t>(type_of(m)), body, st);
    ASSERT_TRUE(back.ok()) << to_string(type_of(m)) << ": " << back.err().describe();
    expect_same(*back, m);
    st.account(m);
    EXPECT_EQ(st.next_seq, *session_seq(m) + 1);
  }
  // A record whose seq is not the next one cannot leave it out.
  std::vector<std::uint8_t> body;
  EXPECT_FALSE(encode_compact_body(make_parameters(99), st, {}, body).ok());
  EXPECT_TRUE(body.empty());
}

TEST(AnalogRecords, StoredNumbersCompareBitForBit) {
  const float nan = std::bit_cast<float>(0x7FC01234u);
  const analog a = make_analog(1, 0, 1, {nan, -0.0f}, 2);
  analog b = a;
  EXPECT_TRUE(a == b);
  b.stored[1] = 0.0f;
  EXPECT_FALSE(a == b);
  b = a;
  b.stored[0] = std::bit_cast<float>(0x7FC01235u);
  EXPECT_FALSE(a == b);
  b = a;
  b.channel_count = 1;
  EXPECT_FALSE(a == b);
}

TEST(AnalogRecords, ChannelTableIsWrittenAsRunsOfEqualChannels) {
  const descriptor d = table_descriptor();
  descriptor plain = d;
  plain.position_units = units::millimetres;
  plain.channels.clear();
  // 4 runs (3 markers, 2 angles, 1 moment, 1 power): run count u16, then per run count u16,
  // kind u8, unit str8, bound f64, exponent i8.
  const std::size_t runs = 2 + (2 + 1 + 1 + 2 + 8 + 1) + (2 + 1 + 1 + 3 + 8 + 1) + (2 + 1 + 1 + 6 + 8 + 1) +
                           (2 + 1 + 1 + 4 + 8 + 1);
  EXPECT_EQ(v1_body(d).size(), v1_body(plain).size() + runs);
  // Version 2: the same runs with varint counts and a ZigZag exponent.
  std::vector<std::uint8_t> b2, p2;
  ASSERT_TRUE(encode_compact_body(d, {}, {}, b2).ok());
  ASSERT_TRUE(encode_compact_body(plain, {}, {}, p2).ok());
  EXPECT_EQ(b2.size(), p2.size() + runs - 4 - 1);
  // Not merged runs read as the same table (writers merge; readers take any split).
  auto split = v1_body(d);
  const auto labels_end = v1_body(plain).size() - 4 - d.codec_descriptor.size();
  ASSERT_EQ(split[labels_end], 4);
  split[labels_end] = 5;
  const std::vector<std::uint8_t> first_mm{1, 0, 1, 2, 'm', 'm', 0, 0, 0, 0, 0, 0, 0xE0, 0x3F, 0};
  split[labels_end + 2] = 2;  // the markers' run covers 2, a run of 1 marker follows
  split.insert(split.begin() + std::ptrdiff_t(labels_end + 2 + 15), first_mm.begin(), first_mm.end());
  const auto back = parse_body(static_cast<std::uint16_t>(record_type::descriptor), split);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_TRUE(*back == message(d));
}

TEST(AnalogRecords, WriterPicksTheSmallestApplicableCoding) {
  const auto coding_of = [](std::vector<float> v, std::uint16_t channels) {
    const auto body = v1_body(make_analog(1, 0, 1, std::move(v), channels));
    return body.at(k_v1_coding_at);
  };
  EXPECT_EQ(coding_of(adc_values(100, 4, 1), 4), 2);         // int16 counts
  EXPECT_EQ(coding_of(adc_values(100, 4, 1, 40000), 4), 3);  // unsigned counts above 32767
  // Otherwise one of the two float codings (the bits, or their per-channel deltas).
  const auto is_float = [](std::uint8_t c) { return c == 1 || c == 4; };
  auto v = adc_values(100, 4, 1);
  v[3] = 0.5f;
  EXPECT_PRED1(is_float, coding_of(v, 4));  // a fraction
  v = adc_values(100, 4, 1);
  v[3] = -0.0f;
  EXPECT_PRED1(is_float, coding_of(v, 4));  // -0 is no integer word: it must come back as -0
  v = adc_values(100, 4, 1, 35000);
  v[0] = -1;
  EXPECT_PRED1(is_float, coding_of(v, 4));  // neither int16 nor uint16 holds both
  // A smooth float signal takes the deltas; white bits do not.
  std::vector<float> smooth(400), noise(400);
  for (std::size_t i = 0; i < smooth.size(); ++i) {
    smooth[i] = float(std::sin(double(i) / 50.0) * 3.7);
  }
  std::uint32_t x = 2463534242u;  // xorshift32: mantissas without structure
  for (auto& n : noise) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    n = std::bit_cast<float>(0x3F800000u | (x & 0x007FFFFFu));
  }
  EXPECT_EQ(coding_of(smooth, 1), 4);
  EXPECT_EQ(coding_of(noise, 1), 1);
  // Counts in [0, 32767] fit both: the smaller wins, and decodes back exactly.
  const auto both = adc_values(200, 2, 5, 10000);
  const auto body = v1_body(make_analog(1, 0, 1, both, 2));
  EXPECT_TRUE(body.at(k_v1_coding_at) == 2 || body.at(k_v1_coding_at) == 3);
  const auto back = parse_body(static_cast<std::uint16_t>(record_type::analog), body);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_EQ(bits(std::get<analog>(*back).stored), bits(both));
  // Deltas per channel make int16 counts smaller than their float words.
  auto words = adc_values(2000, 4, 9);
  const auto coded = v1_body(make_analog(1, 0, 1, words, 4)).size();
  words[0] = 0.5f;
  EXPECT_LT(coded, v1_body(make_analog(1, 0, 1, words, 4)).size());
}

TEST(AnalogRecords, RecordingsOfBothVersionsReadBackEqual) {
  const auto session = analog_session();
  for (std::uint16_t version : {std::uint16_t(1), std::uint16_t(2)}) {
    SCOPED_TRACE(version);
    recording_writer writer(recording_options{.version = version});
    std::vector<std::uint8_t> file;
    writer.begin(file);
    for (const auto& m : session) {
      auto ok = writer.append(m, file);
      ASSERT_TRUE(ok.ok()) << to_string(type_of(m)) << ": " << ok.err().describe();
    }
    ASSERT_TRUE(writer.finish(file).ok());
    const auto c = read_recording(file);
    ASSERT_FALSE(c.failure) << c.failure->describe();
    ASSERT_EQ(c.records.size(), session.size() + 1);  // and the INDEX
    for (std::size_t i = 0; i < session.size(); ++i) expect_same(c.records[i].body, session[i]);
  }
}

// ---- malformed bodies -------------------------------------------------------------------------

constexpr auto k_descriptor = static_cast<std::uint16_t>(record_type::descriptor);
constexpr auto k_parameters = static_cast<std::uint16_t>(record_type::parameters);
constexpr auto k_setup = static_cast<std::uint16_t>(record_type::analog_setup);
constexpr auto k_analog = static_cast<std::uint16_t>(record_type::analog);

void put_le(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) b.at(at + std::size_t(i)) = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t get_le(const std::vector<std::uint8_t>& b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= std::uint64_t(b.at(at + std::size_t(i))) << (8 * i);
  return v;
}

// The body refused, and its problem named (a substring of the message).
void expect_refused(std::uint16_t type, const std::vector<std::uint8_t>& body, const std::string& problem) {
  const auto r = parse_body(type, body);
  ASSERT_FALSE(r.ok()) << problem;
  EXPECT_NE(r.err().message.find(problem), std::string::npos) << r.err().message;
}
void expect_refused_v2(std::uint16_t type, const std::vector<std::uint8_t>& body, const compact_state& st,
                       const std::string& problem) {
  const auto r = parse_compact_body(type, body, st);
  ASSERT_FALSE(r.ok()) << problem;
  EXPECT_NE(r.err().message.find(problem), std::string::npos) << r.err().message;
}
void expect_encode_refused(const message& m, const std::string& problem) {
  std::vector<std::uint8_t> out{7};
  const auto r = encode(m, out);
  ASSERT_FALSE(r.ok()) << problem;
  EXPECT_NE(r.err().message.find(problem), std::string::npos) << r.err().message;
  EXPECT_EQ(out, std::vector<std::uint8_t>{7});
  std::vector<std::uint8_t> body;
  compact_state st;
  if (const auto seq = session_seq(m)) st.next_seq = *seq;
  EXPECT_FALSE(encode_compact_body(m, st, {}, body).ok()) << problem;
  EXPECT_TRUE(body.empty());
}

TEST(AnalogRecords, EveryShorterBodyIsRefused) {
  const auto session = analog_session();
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& m = session[i + (i == 3 ? 3 : 0)];
    const auto type = static_cast<std::uint16_t>(type_of(m));
    const auto body = v1_body(m);
    for (std::size_t n = 0; n < body.size(); ++n)
      ASSERT_FALSE(parse_body(type, std::span(body).first(n)).ok()) << to_string(type_of(m)) << " cut at " << n;
    // Version 2: the opaque codec rest of a DESCRIPTOR may end anywhere; everything before it not.
    compact_state st;
    st.next_seq = *session_seq(m);
    std::vector<std::uint8_t> b2;
    ASSERT_TRUE(encode_compact_body(m, st, {}, b2).ok());
    const std::size_t keep = type == k_descriptor ? std::get<descriptor>(m).codec_descriptor.size() : 0;
    for (std::size_t n = 0; n + keep < b2.size(); ++n)
      ASSERT_FALSE(parse_compact_body(type, std::span(b2).first(n), st).ok()) << to_string(type_of(m)) << " cut at " << n;
  }
}

TEST(AnalogRecords, MalformedChannelTablesAreRefused) {
  descriptor plain = table_descriptor();
  plain.position_units = units::millimetres;
  plain.channels.clear();
  const std::size_t at = v1_body(plain).size() - 4 - plain.codec_descriptor.size();  // the run count
  const auto good = v1_body(table_descriptor());
  const auto with = [&](std::size_t offset, std::uint64_t v, int n) {
    auto b = good;
    put_le(b, at + offset, v, n);
    return b;
  };
  expect_refused(k_descriptor, with(0, 0, 2), "no runs");
  expect_refused(k_descriptor, with(0, 8, 2), "run count exceeds");
  expect_refused(k_descriptor, with(2, 0, 2), "run of 0 channels");
  expect_refused(k_descriptor, with(2, 6, 2), "exceed the channel count");
  expect_refused(k_descriptor, with(2, 2, 2), "do not cover every channel");
  // The first run: count u16, kind u8, "mm" str8 (3 bytes), bound f64 at +6, exponent i8 at +14.
  expect_refused(k_descriptor, with(2 + 6, std::bit_cast<std::uint64_t>(-1.0), 8), "error bound");
  expect_refused(k_descriptor, with(2 + 6, std::bit_cast<std::uint64_t>(std::nan("")), 8), "error bound");
  expect_refused(k_descriptor, with(2 + 14, 65, 1), "exponent");
  expect_refused(k_descriptor, with(2 + 14, std::uint8_t(-65), 1), "exponent");
  EXPECT_TRUE(parse_body(k_descriptor, with(2 + 14, std::uint8_t(-64), 1)).ok());
  // Units other than 1 and 2.
  auto units3 = v1_body(plain);
  const std::size_t units_at = 8 + 16 + 4 + 8 + 8 + 8;
  ASSERT_EQ(units3.at(units_at), 1);
  units3[units_at] = 3;
  expect_refused(k_descriptor, units3, "unknown units");
  units3[units_at] = 0;
  expect_refused(k_descriptor, units3, "unknown units");
  // Units 2 without a table (the bytes of a marker-only DESCRIPTOR).
  auto no_table = v1_body(plain);
  no_table[units_at] = 2;
  EXPECT_FALSE(parse_body(k_descriptor, no_table).ok());

  // What a writer refuses.
  descriptor d = table_descriptor();
  d.channels.pop_back();
  expect_encode_refused(d, "one entry per label");
  d = table_descriptor();
  d.position_units = units::millimetres;
  expect_encode_refused(d, "needs units = 2");
  d = table_descriptor();
  d.labels.clear();
  d.channels.clear();
  expect_encode_refused(d, "at least one channel");
  d = table_descriptor();
  d.channels[4].scale_exponent = -65;
  expect_encode_refused(d, "exponent");
  d = table_descriptor();
  d.channels[4].error_bound = std::numeric_limits<double>::infinity();
  expect_encode_refused(d, "error bound");
  d = table_descriptor();
  d.channels[4].unit = std::string(256, 'u');
  expect_encode_refused(d, "unit longer");

  // Version 2: the exponent is a ZigZag varint, bounded as in version 1.
  compact_state st;
  std::vector<std::uint8_t> b2;
  d = table_descriptor();
  d.channels.back().scale_exponent = 64;
  ASSERT_TRUE(encode_compact_body(d, st, {}, b2).ok());
  const std::size_t exp_at = b2.size() - d.codec_descriptor.size() - 2;
  ASSERT_EQ(b2.at(exp_at), 0x80);  // zigzag(64) = 128 takes two bytes: 0x80 0x01
  ASSERT_EQ(b2.at(exp_at + 1), 0x01);
  EXPECT_TRUE(parse_compact_body(k_descriptor, b2, st).ok());
  b2[exp_at] = 0x82;  // zigzag(65) = 130
  expect_refused_v2(k_descriptor, b2, st, "exponent");
}

TEST(AnalogRecords, MalformedParametersAreRefused) {
  const auto good = v1_body(make_parameters(5));
  const std::size_t size_at = 8 + 1 + 1;
  const auto plain = get_le(good, size_at, 4);
  const auto with_size = [&](std::uint64_t v) {
    auto b = good;
    put_le(b, size_at, v, 4);
    return b;
  };
  expect_refused(k_parameters, with_size(0), "size outside");
  expect_refused(k_parameters, with_size(k_max_parameters_size + 1), "size outside");
  // The zstd frame's own content size is not the stated one: refused before decompressing.
  expect_refused(k_parameters, with_size(plain + 1), "not one zstd frame of its stated size");
  expect_refused(k_parameters, with_size(plain - 1), "not one zstd frame of its stated size");
  // A frame with a byte more after it, inside the blob.
  auto longer = good;
  longer.push_back(0);
  put_le(longer, size_at + 4, get_le(good, size_at + 4, 4) + 1, 4);
  expect_refused(k_parameters, longer, "exactly one zstd frame");
  // Damaged compressed bytes.
  auto damaged = good;
  damaged[damaged.size() - 5] ^= 0xFF;
  EXPECT_FALSE(parse_body(k_parameters, damaged).ok());
  auto format0 = good;
  format0[8] = 0;
  expect_refused(k_parameters, format0, "format 0");

  parameters p = make_parameters(5);
  p.section.clear();
  expect_encode_refused(p, "section is empty");
  p = make_parameters(5);
  p.format = 0;
  expect_encode_refused(p, "format 0");

  // Version 2: the size is a varint, the frame the rest.
  compact_state st;
  st.next_seq = 5;
  std::vector<std::uint8_t> b2;
  ASSERT_TRUE(encode_compact_body(make_parameters(5), st, {}, b2).ok());
  ASSERT_EQ(b2[2] & 0x80, 0x80);  // a two-byte size
  auto lie = b2;
  lie[2] = static_cast<std::uint8_t>(lie[2] + 1);
  expect_refused_v2(k_parameters, lie, st, "not one zstd frame of its stated size");
  EXPECT_FALSE(parse_compact_body(k_parameters, b2, compact_state{}).ok());  // no seq to imply
}

TEST(AnalogRecords, MalformedAnalogSetupsAreRefused) {
  const auto good = v1_body(make_setup(5, 2));
  const auto with = [&](std::size_t at, std::uint64_t v, int n) {
    auto b = good;
    put_le(b, at, v, n);
    return b;
  };
  // seq u64, rate f64 at 8, samples per frame u16 at 16, general scale f64 at 18, count u16 at 26.
  expect_refused(k_setup, with(8, std::bit_cast<std::uint64_t>(0.0), 8), "rate");
  expect_refused(k_setup, with(8, std::bit_cast<std::uint64_t>(std::nan("")), 8), "rate");
  expect_refused(k_setup, with(16, 0, 2), "samples per frame");
  expect_refused(k_setup, with(18, std::bit_cast<std::uint64_t>(std::numeric_limits<double>::infinity()), 8),
                 "general scale");
  expect_refused(k_setup, with(26, 0, 2), "left over");
  auto none = with(26, 0, 2);
  none.resize(28);
  expect_refused(k_setup, none, "channel count outside");
  expect_refused(k_setup, with(26, 3, 2), "");      // a channel more than the body holds
  expect_refused(k_setup, with(26, 60000, 2), "exceeds the body");
  // The first channel: three str8 ("Force.Fz0" 10, "Force plate 0" 14, "N" 2), then scale, offset.
  const std::size_t scale_at = 28 + 10 + 14 + 2;
  expect_refused(k_setup, with(scale_at, std::bit_cast<std::uint64_t>(std::nan("")), 8), "scale and offset");
  expect_refused(k_setup, with(scale_at + 8, std::bit_cast<std::uint64_t>(-std::numeric_limits<double>::infinity()), 8),
                 "scale and offset");
  analog_setup s = make_setup(5);
  s.samples_per_frame = 65536;
  expect_encode_refused(s, "samples per frame");
  s = make_setup(5);
  s.channels.clear();
  expect_encode_refused(s, "channel count");
  s = make_setup(5);
  s.channels[1].description = std::string(256, 'd');
  expect_encode_refused(s, "longer than 255");
}

TEST(AnalogRecords, MalformedAnalogBodiesAreRefused) {
  const auto good = v1_body(make_analog(5, 100, 4, adc_values(40, 2, 1), 2));
  const auto with = [&](std::size_t at, std::uint64_t v, int n) {
    auto b = good;
    put_le(b, at, v, n);
    return b;
  };
  // seq u64, frame_begin u64 at 8, frame_count u32 at 16, channel_count u16 at 20, coding u8 at 22,
  // value_count u32 at 23, blob32 at 27.
  ASSERT_TRUE(parse_body(k_analog, good).ok());
  expect_refused(k_analog, with(8, UINT64_MAX - 2, 8), "overflows");
  expect_refused(k_analog, with(16, 0, 4), "frame count 0");
  expect_refused(k_analog, with(20, 0, 2), "channel count outside");
  expect_refused(k_analog, with(22, 5, 1), "unknown ANALOG coding");
  expect_refused(k_analog, with(22, 0, 1), "unknown ANALOG coding");
  expect_refused(k_analog, with(22, 1, 1), "not one zstd frame of its stated size");  // 2-byte words as floats
  expect_refused(k_analog, with(23, 0, 4), "value count outside");
  expect_refused(k_analog, with(23, k_max_analog_values + 1, 4), "value count outside");
  expect_refused(k_analog, with(23, 41, 4), "not a multiple of the channel count");
  expect_refused(k_analog, with(23, 44, 4), "not one zstd frame of its stated size");
  expect_refused(k_analog, with(23, 0xFFFFFFFF, 4), "value count outside");
  // 80 values of 2 channels are 40 samples: not a whole number a frame for 3 frames, nor whole
  // samples of 3 channels.
  expect_refused(k_analog, with(16, 3, 4), "not frames x samples x channels");
  expect_refused(k_analog, with(20, 3, 2), "not a multiple of the channel count");  // 40 values, 3 channels
  auto damaged = good;
  damaged[damaged.size() - 3] ^= 0x55;
  EXPECT_FALSE(parse_body(k_analog, damaged).ok());

  expect_encode_refused(make_analog(5, 100, 0, adc_values(4, 2, 1), 2), "frame range");
  expect_encode_refused(make_analog(5, 100, 4, {}, 2), "value count");
  expect_encode_refused(make_analog(5, 100, 4, adc_values(4, 2, 1), 0), "channel count 0");
  expect_encode_refused(make_analog(5, 100, 3, adc_values(4, 2, 1), 2), "value count");
  expect_encode_refused(make_analog(5, 0, 1ull << 32, adc_values(4, 2, 1), 2), "longer than 2^32");

  // Version 2.
  compact_state st;
  st.next_seq = 5;
  std::vector<std::uint8_t> b2;
  ASSERT_TRUE(encode_compact_body(make_analog(5, 100, 4, adc_values(40, 2, 1), 2), st, {}, b2).ok());
  // frame_begin varint (100: 1 byte), count 4, channels 2, coding, value count 40, frame.
  ASSERT_EQ(b2[0], 100);
  auto v = b2;
  v[1] = 0;
  expect_refused_v2(k_analog, v, st, "range is empty");
  v = b2;
  v[2] = 0;
  expect_refused_v2(k_analog, v, st, "channel count outside");
  v = b2;
  v[4] = 42;
  expect_refused_v2(k_analog, v, st, "not one zstd frame of its stated size");
  v = b2;
  v[3] = 9;
  expect_refused_v2(k_analog, v, st, "unknown ANALOG coding");
  v = b2;
  v[4] = 0;
  expect_refused_v2(k_analog, v, st, "value count outside");
  // A value count of 2^24 + 1 (a four-byte varint).
  v = b2;
  v.erase(v.begin() + 4);
  const std::vector<std::uint8_t> big{0x81, 0x80, 0x80, 0x08};
  v.insert(v.begin() + 4, big.begin(), big.end());
  expect_refused_v2(k_analog, v, st, "value count outside");
}

// ---- session rules -----------------------------------------------------------------------------

struct rules {
  session_validator v;
  std::uint64_t seq = 10;
  result<void> check(message m) {
    // Renumber: each record takes the next seq.
    std::visit(
        [this](auto& r) {
          if constexpr (requires { r.seq; }) r.seq = seq;
        },
        m);
    auto ok = v.check(m);
    if (ok) ++seq;
    return ok;
  }
};

analog frames(std::uint64_t begin, std::uint64_t count, std::uint16_t channels = 3, std::uint32_t spf = 10) {
  return make_analog(0, begin, count, adc_values(count * spf, channels, std::uint32_t(begin)), channels);
}

TEST(AnalogRecords, SessionRules) {
  {
    rules r;
    EXPECT_FALSE(r.check(make_parameters(0)).ok());  // before any DESCRIPTOR
    EXPECT_FALSE(r.check(make_setup(0)).ok());
    ASSERT_TRUE(r.check(table_descriptor()).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame, 5)).ok());  // ANALOG before ANALOG_SETUP
    ASSERT_TRUE(r.check(make_parameters(0)).ok());
    EXPECT_FALSE(r.check(make_parameters(0)).ok());  // one an epoch
    ASSERT_TRUE(r.check(make_setup(0)).ok());
    EXPECT_FALSE(r.check(make_setup(0)).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame - 1, 5)).ok());  // before the DESCRIPTOR's first frame
    ASSERT_TRUE(r.check(frames(k_first_frame, 5)).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame + 4, 5)).ok());  // overlaps
    EXPECT_FALSE(r.check(frames(k_first_frame, 2)).ok());      // goes back
    ASSERT_TRUE(r.check(frames(k_first_frame + 5, 5)).ok());   // adjacent
    ASSERT_TRUE(r.check(frames(k_first_frame + 20, 1)).ok());  // frames without analog between
    // Wrong value counts: samples per frame or channels not the setup's.
    EXPECT_FALSE(r.check(frames(k_first_frame + 30, 2, 3, 9)).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame + 30, 2, 2, 10)).ok());
    auto wrong = frames(k_first_frame + 30, 2);
    wrong.frame_end = wrong.frame_begin + 1;  // 60 values are 2 frames, not 1
    EXPECT_FALSE(r.check(wrong).ok());
    // A rejected record changed nothing: the next valid one is accepted with the same seq.
    ASSERT_TRUE(r.check(frames(k_first_frame + 30, 2)).ok());
    // A new epoch: its own PARAMETERS and ANALOG_SETUP, and ANALOG only after its setup.
    descriptor d2 = table_descriptor();
    d2.epoch = 2;
    d2.first_frame = k_first_frame + 100;
    ASSERT_TRUE(r.check(d2).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame + 100, 2)).ok());
    ASSERT_TRUE(r.check(make_parameters(0)).ok());
    ASSERT_TRUE(r.check(make_setup(0, 2, 4)).ok());
    EXPECT_FALSE(r.check(frames(k_first_frame + 99, 2, 2, 4)).ok());
    ASSERT_TRUE(r.check(frames(k_first_frame + 100, 2, 2, 4)).ok());
    // A DESCRIPTOR repeated in the same epoch keeps its setup.
    descriptor again = d2;
    ASSERT_TRUE(r.check(again).ok());
    EXPECT_FALSE(r.check(make_setup(0, 2, 4)).ok());
    ASSERT_TRUE(r.check(frames(k_first_frame + 102, 2, 2, 4)).ok());
  }
  // The same rules in a recording: the writer refuses what a reader would reject.
  for (std::uint16_t version : {std::uint16_t(1), std::uint16_t(2)}) {
    recording_writer writer(recording_options{.version = version});
    std::vector<std::uint8_t> file;
    writer.begin(file);
    ASSERT_TRUE(writer.append(table_descriptor(10), file).ok());
    EXPECT_FALSE(writer.append(make_analog(11, k_first_frame, 1, adc_values(10, 3, 1), 3), file).ok());
    ASSERT_TRUE(writer.append(make_setup(11), file).ok());
    ASSERT_TRUE(writer.append(make_analog(12, k_first_frame, 1, adc_values(10, 3, 1), 3), file).ok());
    EXPECT_FALSE(writer.append(make_analog(13, k_first_frame, 1, adc_values(10, 3, 1), 3), file).ok());
  }
}

}  // namespace
}  // namespace knotstream::protocol
