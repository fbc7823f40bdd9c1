// Golden byte vectors of protocol version 1, written by hand from docs/protocol.md field by
// field. CRCs were computed with a separate bitwise (table-free) CRC-32C implementation, not with
// the library. These vectors pin version 1: they must never change.
#include <gtest/gtest.h>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

using test::hex;

session_id sid() {
  session_id s{};
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<std::uint8_t>(i);
  return s;
}
nonce make_nonce(std::uint8_t first) {
  nonce n{};
  for (std::size_t i = 0; i < n.size(); ++i) n[i] = static_cast<std::uint8_t>(first + i);
  return n;
}

constexpr const char* k_sid = "00 01 02 03 04 05 06 07 08 09 0a 0b 0c 0d 0e 0f";
constexpr const char* k_nonce20 =
    "20 21 22 23 24 25 26 27 28 29 2a 2b 2c 2d 2e 2f 30 31 32 33 34 35 36 37 38 39 3a 3b 3c 3d 3e 3f";
constexpr const char* k_nonce40 =
    "40 41 42 43 44 45 46 47 48 49 4a 4b 4c 4d 4e 4f 50 51 52 53 54 55 56 57 58 59 5a 5b 5c 5d 5e 5f";

struct golden {
  const char* name;
  message value;
  std::uint16_t flags;
  std::vector<std::uint8_t> bytes;
};

std::vector<golden> goldens() {
  std::vector<golden> g;
  g.push_back({"CHALLENGE",
               challenge{1, 1, sid(), make_nonce(0x20), true, "kd"}, 0,
               test::concat({hex("01 00 | 00 00 | 38 00 00 00"),            // type, flags, length 56
                             hex("01 00 | 01 00"), hex(k_sid), hex(k_nonce20),  // versions, session, nonce
                             hex("01 | 02 6b 64"),                              // auth_required, "kd"
                             hex("78 cf 08 58")})});
  g.push_back({"HELLO",
               hello{1, 2, 0xF, role::recorder, "rec", make_nonce(0x40), bytes(32, 0xAA)}, 0,
               test::concat({hex("02 00 | 00 00 | 4e 00 00 00"),
                             hex("01 00 | 02 00 | 0f 00 00 00 | 02 | 03 72 65 63"), hex(k_nonce40),
                             hex("20"), std::vector<std::uint8_t>(32, 0xAA), hex("de bd 6a d9")})});
  g.push_back({"WELCOME",
               welcome{1, 3, sid(), 7, 1000000000, -1, {}}, 0,
               test::concat({hex("03 00 | 00 00 | 2b 00 00 00"), hex("01 00 | 03 00 00 00"), hex(k_sid),
                             hex("07 00 00 00 | 00 ca 9a 3b 00 00 00 00 | ff ff ff ff ff ff ff ff | 00"),
                             hex("2a 7d 08 20")})});
  g.push_back({"SUBSCRIBE", subscribe{delivery::live, {"LASI", "R*"}}, 0,
               hex("04 00 | 00 00 | 0b 00 00 00 | 02 | 02 00 | 04 4c 41 53 49 | 02 52 2a | 24 8e 2a ba")});
  g.push_back({"RESUME", resume{sid(), 0x0102030405060708ull, delivery::record, {}}, 0,
               test::concat({hex("05 00 | 00 00 | 1b 00 00 00"), hex(k_sid),
                             hex("08 07 06 05 04 03 02 01 | 01 | 00 00 | 22 61 58 f9")})});
  g.push_back({"PING", ping{1, 256}, 0,
               hex("06 00 | 00 00 | 10 00 00 00 | 01 00 00 00 00 00 00 00 | 00 01 00 00 00 00 00 00 |"
                   "2c 39 6b f7")});
  g.push_back({"PONG", pong{1, 256, 300, 301}, 0,
               hex("07 00 | 00 00 | 20 00 00 00 | 01 00 00 00 00 00 00 00 | 00 01 00 00 00 00 00 00 |"
                   "2c 01 00 00 00 00 00 00 | 2d 01 00 00 00 00 00 00 | c9 cd 76 25")});
  g.push_back({"HEARTBEAT", heartbeat{5, true}, 0,
               hex("08 00 | 00 00 | 09 00 00 00 | 05 00 00 00 00 00 00 00 | 01 | 37 b6 26 45")});
  g.push_back({"ERROR", error_record{3, "bad proof"}, 0,
               hex("09 00 | 00 00 | 0d 00 00 00 | 03 00 | 09 00 62 61 64 20 70 72 6f 6f 66 | d1 a1 86 3c")});
  g.push_back({"END", end{11, end_reason::source_ended, 1000, 2, 50, 4096}, 0,
               hex("0a 00 | 00 00 | 29 00 00 00 | 0b 00 00 00 00 00 00 00 | 02 | e8 03 00 00 00 00 00 00 |"
                   "02 00 00 00 00 00 00 00 | 32 00 00 00 00 00 00 00 | 00 10 00 00 00 00 00 00 | bf 7b cb 74")});
  g.push_back({"STATS_REQUEST", stats_request{}, 0, hex("0b 00 | 00 00 | 00 00 00 00 | 39 31 57 15")});
  g.push_back({"STATS", stats{{{"clients", 2.0}}}, 0,
               hex("0c 00 | 00 00 | 12 00 00 00 | 01 00 | 07 63 6c 69 65 6e 74 73 | 00 00 00 00 00 00 00 40 |"
                   "b4 1b 09 c7")});
  g.push_back({"SYNC_REQUEST", sync_request{}, 0, hex("0d 00 | 00 00 | 00 00 00 00 | 1a 49 32 a6")});
  g.push_back({"DESCRIPTOR",
               descriptor{1, sid(), 1, 100.0, 1, 0.5, units::millimetres, "Sim", "", {"A", "BC"},
                          bytes{0xde, 0xad, 0xbe}, {}},
               0,
               test::concat({hex("10 00 | 00 00 | 48 00 00 00 | 01 00 00 00 00 00 00 00"), hex(k_sid),
                             hex("01 00 00 00 | 00 00 00 00 00 00 59 40 | 01 00 00 00 00 00 00 00 |"
                                 "00 00 00 00 00 00 e0 3f | 01 | 03 53 69 6d | 00 | 02 00 | 01 41 | 02 42 43 |"
                                 "03 00 00 00 de ad be | 47 57 63 bb")})});
  g.push_back({"KNOTS", knots{2, 1, 1, 101, bytes{1, 2, 3, 4}}, 0,
               hex("11 00 | 00 00 | 24 00 00 00 | 02 00 00 00 00 00 00 00 | 01 00 00 00 |"
                   "01 00 00 00 00 00 00 00 | 65 00 00 00 00 00 00 00 | 04 00 00 00 01 02 03 04 | ea 6c f2 d0")});
  g.push_back({"KNOTS resent", knots{2, 1, 1, 101, bytes{1, 2, 3, 4}}, k_flag_resent,
               hex("11 00 | 01 00 | 24 00 00 00 | 02 00 00 00 00 00 00 00 | 01 00 00 00 |"
                   "01 00 00 00 00 00 00 00 | 65 00 00 00 00 00 00 00 | 04 00 00 00 01 02 03 04 | 7a ea 25 23")});
  g.push_back({"SYNC", sync{3, 1, 101, bytes{0x55, 0x66}}, 0,
               hex("12 00 | 00 00 | 1a 00 00 00 | 03 00 00 00 00 00 00 00 | 01 00 00 00 |"
                   "65 00 00 00 00 00 00 00 | 02 00 00 00 55 66 | 14 3c 89 9a")});
  g.push_back({"GAP", gap{4, 1, 1, 50, 60}, 0,
               hex("13 00 | 00 00 | 1e 00 00 00 | 04 00 00 00 00 00 00 00 | 01 00 00 00 | 01 00 |"
                   "32 00 00 00 00 00 00 00 | 3c 00 00 00 00 00 00 00 | 52 40 27 38")});
  g.push_back({"DROP", drop{5, 200, 203, drop_reason::counter_jump}, 0,
               hex("14 00 | 00 00 | 19 00 00 00 | 05 00 00 00 00 00 00 00 | c8 00 00 00 00 00 00 00 |"
                   "cb 00 00 00 00 00 00 00 | 02 | 80 6b 64 ce")});
  g.push_back({"SKIP", skip{6, 9, skip_reason::live_policy}, 0,
               hex("15 00 | 00 00 | 11 00 00 00 | 06 00 00 00 00 00 00 00 | 09 00 00 00 00 00 00 00 | 01 |"
                   "89 b5 ff c5")});
  g.push_back({"TIME", time_sync{9, 101, 1000000, 5000, 1700000000000000000ll, 250}, 0,
               hex("16 00 | 00 00 | 30 00 00 00 | 09 00 00 00 00 00 00 00 | 65 00 00 00 00 00 00 00 |"
                   "40 42 0f 00 00 00 00 00 | 88 13 00 00 00 00 00 00 | 00 00 2a 36 fe 9c 97 17 |"
                   "fa 00 00 00 00 00 00 00 | 31 d6 f5 8b")});
  g.push_back({"DEVICE_EVENT", device_event{10, device_event_kind::disconnected, 300, "unplugged"}, 0,
               hex("17 00 | 00 00 | 1c 00 00 00 | 0a 00 00 00 00 00 00 00 | 02 | 2c 01 00 00 00 00 00 00 |"
                   "09 00 75 6e 70 6c 75 67 67 65 64 | 59 40 58 e3")});
  g.push_back({"INDEX", index{{{3, 101, 16}}}, 0,
               hex("20 00 | 00 00 | 1c 00 00 00 | 01 00 00 00 | 03 00 00 00 00 00 00 00 |"
                   "65 00 00 00 00 00 00 00 | 10 00 00 00 00 00 00 00 | 26 a2 43 f8")});
  g.push_back({"unknown type 0x7FFF", unknown_record{0x7FFF, bytes{'x', 'y'}}, 0,
               hex("ff 7f | 00 00 | 02 00 00 00 | 78 79 | c3 cf 78 cb")});
  return g;
}

const decoder_options k_records_only{.expect_preamble = false, .validate_session = false};

TEST(Golden, EncoderProducesEachVector) {
  for (const auto& g : goldens()) {
    auto bytes = encode_record(g.value, g.flags);
    ASSERT_TRUE(bytes.ok()) << g.name << ": " << bytes.err().describe();
    EXPECT_EQ(*bytes, g.bytes) << g.name;
  }
}

TEST(Golden, DecoderReadsEachVectorUnderEverySplit) {
  for (const auto& g : goldens()) {
    SCOPED_TRACE(g.name);
    const auto r = test::decode_every_way(g.bytes, k_records_only);
    ASSERT_FALSE(r.failure) << r.failure->describe();
    ASSERT_EQ(r.records.size(), 1u);
    EXPECT_EQ(r.records[0].flags, g.flags);
    EXPECT_TRUE(r.records[0].body == g.value);
    EXPECT_EQ(r.buffered, 0u);
  }
}

TEST(Golden, Preamble) {
  std::vector<std::uint8_t> out;
  encode_preamble(out);
  EXPECT_EQ(out, hex("4b 4e 53 54 | 01 00 | 00 00"));
}

TEST(Golden, FileHeader) {
  std::vector<std::uint8_t> out;
  encode_file_header(out, 1);
  EXPECT_EQ(out, hex("4b 4e 53 54 52 45 43 00 | 01 00 | 00 00 | ef 2e ba fe"));
  EXPECT_TRUE(check_file_header(out).ok());
}

// A whole valid stream: preamble then the session records of the vectors above, in order, so
// the session rules (sequence, SKIP, epochs) hold; decoded identically under every split.
TEST(Golden, ValidStreamUnderEverySplit) {
  const auto g = goldens();
  auto pick = [&](std::string_view name) {
    for (const auto& x : g)
      if (name == x.name) return x;
    ADD_FAILURE() << name;
    return g[0];
  };
  std::vector<std::string_view> order{"DESCRIPTOR", "KNOTS", "SYNC", "GAP", "DROP",
                                      "SKIP", "TIME", "DEVICE_EVENT", "unknown type 0x7FFF", "END"};
  std::vector<std::uint8_t> stream = hex("4b 4e 53 54 01 00 00 00");
  for (auto n : order) {
    const auto x = pick(n);
    stream.insert(stream.end(), x.bytes.begin(), x.bytes.end());
  }
  const auto r = test::decode_every_way(stream);
  ASSERT_FALSE(r.failure) << r.failure->describe();
  ASSERT_EQ(r.records.size(), order.size());
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_TRUE(r.records[i].body == pick(order[i]).value) << order[i];
}

}  // namespace
}  // namespace knotstream::protocol
