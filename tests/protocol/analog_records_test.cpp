// The channel table of a DESCRIPTOR (units = 2) and the PARAMETERS, ANALOG_SETUP and ANALOG
// records (docs/protocol.md §4.12.1, §4.21-4.23): version 1 and version 2 bodies, recordings,
// malformed bodies and the session rules.
#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <cmath>
#include <limits>
#include <random>

#include "knotstream/protocol/body_parser.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/session_validator.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

constexpr std::uint64_t k_first_frame = 500;

// Markers, then joint angles and moments with their own units and bounds, as a Vicon C3D's
// POINT:ANGLES and POINT:MOMENTS arrive.
descriptor table_descriptor(std::uint64_t seq = 10) {
  descriptor d;
  d.seq = seq;
  d.session = session_id{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = k_first_frame;
  d.error_bound_mm = 0.5;
  d.position_units = units::per_channel;
  d.device_model = "Vicon Nexus";
  d.device_serial = "c3d";
  d.labels = {"LASI", "RASI", "LPSI", "LKneeAngles", "RKneeAngles", "LKneeMoment", "RHipPower"};
  const channel_info mm{channel_kind::marker, "mm", 0.5, 0};
  const channel_info deg{channel_kind::angle, "deg", 0.01, 6};
  const channel_info nmm{channel_kind::moment, "Nmm/kg", 0.1, 3};
  d.channels = {mm, mm, mm, deg, deg, nmm, channel_info{static_cast<channel_kind>(200), "W/kg", 0, -64}};
  d.codec_descriptor = {3, 0, 1, 2};
  return d;
}

parameters make_parameters(std::uint64_t seq) {
  parameters p;
  p.seq = seq;
  p.processor = 84;
  // A parameter section's shape: a 4-byte header, then named groups and parameters.
  std::mt19937 rng(7);
  for (int block = 0; block < 3; ++block) {
    for (const char* name : {"POINT", "ANALOG", "USED", "LABELS", "DESCRIPTIONS", "RATE", "SCALE"}) {
      p.section.insert(p.section.end(), name, name + std::strlen(name));
      for (int i = 0; i < 20; ++i) p.section.push_back(static_cast<std::uint8_t>(rng() % 7));
    }
  }
  return p;
}

analog_setup make_setup(std::uint64_t seq, std::uint16_t channels = 3, std::uint32_t samples_per_frame = 10) {
  analog_setup s;
  s.seq = seq;
  s.rate_hz = 1000;
  s.samples_per_frame = samples_per_frame;
  s.general_scale = 0.5;
  for (std::uint16_t c = 0; c < channels; ++c)
    s.channels.push_back({"Force.Fz" + std::to_string(c), "Force plate " + std::to_string(c), "N", 0.25 * (c + 1),
                          c == 0 ? 2048.0 : 0.0});
  return s;
}

// Numbers like a C3D's analog words: int16 ADC counts of a slow signal with noise.
std::vector<float> adc_values(std::size_t samples, std::size_t channels, std::uint32_t seed, int offset = 0) {
  std::mt19937 rng(seed);
  std::vector<float> v;
  for (std::size_t s = 0; s < samples; ++s)
    for (std::size_t c = 0; c < channels; ++c)
      v.push_back(float(offset + std::lround(2000 * std::sin(0.01 * double(s) + double(c)) +
                                             std::uniform_int_distribution<int>(-3, 3)(rng))));
  return v;
}

analog make_analog(std::uint64_t seq, std::uint64_t begin, std::uint64_t frames, std::vector<float> stored,
                   std::uint16_t channels) {
  analog a;
  a.seq = seq;
  a.frame_begin = begin;
  a.frame_end = begin + frames;
  a.stored = std::move(stored);
  a.channel_count = channels;
  return a;
}

// Equal, the stored numbers compared bit for bit (NaN payloads, -0).
std::vector<std::uint32_t> bits(const std::vector<float>& v) {
  std::vector<std::uint32_t> b;
  for (float f : v) b.push_back(std::bit_cast<std::uint32_t>(f));
  return b;
}
void expect_same(const message& got, const message& want) {
  const auto* a = std::get_if<analog>(&got);
  const auto* b = std::get_if<analog>(&want);
  if (a == nullptr || b == nullptr) {
    EXPECT_TRUE(got == want) << to_string(type_of(want));
    return;
  }
  EXPECT_EQ(bits(a->stored), bits(b->stored));
  analog x = *a, y = *b;
  x.stored.clear();
  y.stored.clear();
  EXPECT_TRUE(x == y);
}

// A session with every new record: DESCRIPTOR with a channel table, PARAMETERS, ANALOG_SETUP,
// ANALOG in three codings, a KNOTS in between, END.
std::vector<message> analog_session() {
  std::vector<message> s;
  std::uint64_t seq = 10;
  s.emplace_back(table_descriptor(seq++));
  s.emplace_back(make_parameters(seq++));
  s.emplace_back(make_setup(seq++));
  s.emplace_back(make_analog(seq++, k_first_frame, 20, adc_values(200, 3, 1), 3));
  s.emplace_back(knots{seq++, 1, k_first_frame, k_first_frame + 40, {1, 2, 3, 4}});
  s.emplace_back(make_analog(seq++, k_first_frame + 20, 10, adc_values(100, 3, 2, 40000), 3));
  std::vector<float> floats = adc_values(100, 3, 3);
  for (auto& f : floats) f *= 0.001f;
  floats[5] = std::bit_cast<float>(0x7FC01234u);  // a NaN with a payload
  floats[6] = -0.0f;
  floats[7] = std::numeric_limits<float>::infinity();
  floats[8] = std::numeric_limits<float>::denorm_min();
  s.emplace_back(make_analog(seq++, k_first_frame + 35, 10, floats, 3));
  s.emplace_back(end{seq++, end_reason::source_ended, 45, 0, 1, 4});
  return s;
}

// Fed whole, byte by byte and split in two at every byte (test::decode_every_way compares with
// ==, which a NaN never passes): the records of `want` every time.
void expect_decodes_to(std::span<const std::uint8_t> bytes, decoder_options o, std::uint16_t version,
                       const std::vector<message>& want) {
  const auto decode = [&](const std::vector<std::size_t>& cuts) {
    record_decoder dec(o);
    dec.set_record_version(version);
    std::vector<record> got;
    std::size_t at = 0;
    for (std::size_t cut : cuts) {
      (void)dec.feed(bytes.subspan(at, cut - at), got);
      at = cut;
    }
    (void)dec.feed(bytes.subspan(at), got);
    EXPECT_FALSE(dec.failure()) << dec.failure()->describe();
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < want.size(); ++i) expect_same(got[i].body, want[i]);
  };
  decode({});
  std::vector<std::size_t> every;
  for (std::size_t i = 1; i < bytes.size(); ++i) every.push_back(i);
  decode(every);
  for (std::size_t cut = 1; cut < bytes.size() && !::testing::Test::HasFailure(); ++cut) decode({cut});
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
  expect_decodes_to(bytes, {}, 1, session);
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
  expect_decodes_to(bytes, o, 2, session);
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
  auto v = adc_values(100, 4, 1);
  v[3] = 0.5f;
  EXPECT_EQ(coding_of(v, 4), 1);  // a fraction
  v = adc_values(100, 4, 1);
  v[3] = -0.0f;
  EXPECT_EQ(coding_of(v, 4), 1);  // -0 is no integer word: it must come back as -0
  v = adc_values(100, 4, 1, 35000);
  v[0] = -1;
  EXPECT_EQ(coding_of(v, 4), 1);  // neither int16 nor uint16 holds both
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

}  // namespace
}  // namespace knotstream::protocol
