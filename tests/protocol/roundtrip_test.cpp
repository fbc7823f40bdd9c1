// encode -> decode of generated sessions is the identity, whatever the split of the bytes.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/handshake.hpp"
#include "session_builder.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

std::vector<std::uint8_t> encode_stream(const std::vector<message>& session) {
  std::vector<std::uint8_t> out;
  encode_preamble(out);
  for (const auto& m : session) {
    auto r = encode(m, out);
    EXPECT_TRUE(r.ok()) << r.err().describe();
  }
  return out;
}

TEST(RoundTrip, GeneratedSessionsUnderRandomSplits) {
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE(seed);
    const auto session = test::make_session(seed, 200, std::uint16_t(1 + seed * 3));
    const auto bytes = encode_stream(session);
    std::mt19937 rng(seed);
    for (int trial = 0; trial < 5; ++trial) {
      std::vector<std::size_t> cuts;
      for (std::size_t at = 0;;) {
        at += std::uniform_int_distribution<std::size_t>(1, 300)(rng);
        if (at >= bytes.size()) break;
        cuts.push_back(at);
      }
      const auto r = test::decode_split(bytes, cuts, {});
      ASSERT_FALSE(r.failure) << r.failure->describe();
      ASSERT_EQ(r.records.size(), session.size());
      for (std::size_t i = 0; i < session.size(); ++i) ASSERT_TRUE(r.records[i].body == session[i]) << i;
    }
  }
}

TEST(RoundTrip, SmallSessionUnderEverySplit) {
  const auto session = test::make_session(99, 12, 3);
  const auto bytes = encode_stream(session);
  const auto r = test::decode_every_way(bytes);
  ASSERT_FALSE(r.failure) << r.failure->describe();
  EXPECT_EQ(r.records.size(), session.size());
}

TEST(RoundTrip, ControlRecordsAndExtremeValues) {
  std::vector<message> ms{
      challenge{1, 65535, {}, {}, false, std::string(255, 'n')},
      hello{1, 1, 0xFFFFFFFF, role::control, "", {}, {}},
      welcome{65535, 0, {}, 0xFFFFFFFF, std::numeric_limits<std::int64_t>::min(),
              std::numeric_limits<std::int64_t>::max(), bytes(32, 1)},
      subscribe{delivery::record, std::vector<std::string>(1024, std::string(255, '*'))},
      resume{{}, ~0ull, delivery::live, {"a?", ""}},
      pong{~0ull, -1, -2, -3},
      error_record{65535, std::string(1024, 'e')},
      stats{{{"a", -0.0}, {"b", std::numeric_limits<double>::infinity()}, {"c", 1e-300}}},
      sync_request{},
      index{},
  };
  std::vector<std::uint8_t> bytes;
  for (const auto& m : ms) ASSERT_TRUE(encode(m, bytes).ok());
  const auto r = test::decode_whole(bytes, {.expect_preamble = false, .validate_session = false});
  ASSERT_FALSE(r.failure) << r.failure->describe();
  ASSERT_EQ(r.records.size(), ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) EXPECT_TRUE(r.records[i].body == ms[i]) << i;
}

TEST(Handshake, VersionNegotiation) {
  EXPECT_EQ(negotiate_version(1, 1, 1, 1), 1);
  EXPECT_EQ(negotiate_version(1, 3, 1, 2), 2);
  EXPECT_EQ(negotiate_version(2, 3, 1, 5), 3);
  EXPECT_FALSE(negotiate_version(3, 4, 1, 2).has_value());
  EXPECT_FALSE(negotiate_version(0, 0, 0, 0).has_value());
}

TEST(Handshake, ProofMessagesAreTheSpecifiedConcatenation) {
  nonce s{}, c{};
  s.fill(0x11);
  c.fill(0x22);
  session_id id{};
  id.fill(0x33);
  const auto m = client_proof_message(s, c, id, role::recorder, "ab");
  std::vector<std::uint8_t> expected(std::string_view("knotstream-v1-client").begin(),
                                     std::string_view("knotstream-v1-client").end());
  expected.insert(expected.end(), 32, 0x11);
  expected.insert(expected.end(), 32, 0x22);
  expected.insert(expected.end(), 16, 0x33);
  expected.push_back(2);
  expected.push_back('a');
  expected.push_back('b');
  EXPECT_EQ(m, expected);
  const auto sm = server_proof_message(s, c, id, role::recorder);
  EXPECT_EQ(sm.size(), 20u + 32 + 32 + 16 + 1);
  EXPECT_EQ(std::string(sm.begin(), sm.begin() + 20), "knotstream-v1-server");
  EXPECT_TRUE(proofs_equal(m, m));
  auto other = m;
  other.back() ^= 1;
  EXPECT_FALSE(proofs_equal(m, other));
  EXPECT_FALSE(proofs_equal(m, sm));
}

}  // namespace
}  // namespace knotstream::protocol
