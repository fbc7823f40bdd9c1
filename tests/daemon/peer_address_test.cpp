// The admission policy's view of a client address: IPv4-mapped IPv6 addresses are the IPv4
// address they stand for.
#include "knotstream/daemon/peer_address.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace knotstream::daemon {
namespace {

using bytes = std::vector<std::uint8_t>;

bytes v6(std::initializer_list<std::uint8_t> tail) {  // 16 bytes, `tail` at the end
  bytes b(16 - tail.size(), 0);
  b.insert(b.end(), tail);
  return b;
}

TEST(PeerAddress, LoopbackInEachForm) {
  EXPECT_TRUE(is_loopback(bytes{127, 0, 0, 1}));
  EXPECT_TRUE(is_loopback(bytes{127, 1, 2, 3}));  // all of 127.0.0.0/8
  EXPECT_TRUE(is_loopback(v6({1})));              // ::1
  EXPECT_TRUE(is_loopback(v6({0xff, 0xff, 127, 0, 0, 1})));  // ::ffff:127.0.0.1, as an IPv6 listener sees it
  EXPECT_TRUE(is_loopback(v6({0xff, 0xff, 127, 9, 9, 9})));
}

TEST(PeerAddress, OtherAddressesAreNotLoopback) {
  EXPECT_FALSE(is_loopback(bytes{10, 0, 0, 5}));
  EXPECT_FALSE(is_loopback(bytes{128, 0, 0, 1}));
  EXPECT_FALSE(is_loopback(v6({0xff, 0xff, 10, 0, 0, 5})));  // ::ffff:10.0.0.5
  EXPECT_FALSE(is_loopback(v6({0, 0, 127, 0, 0, 1})));       // ::127.0.0.1 (IPv4-compatible, deprecated): not mapped
  EXPECT_FALSE(is_loopback(v6({2})));                        // ::2
  EXPECT_FALSE(is_loopback(v6({})));                         // ::
  bytes fd00(16, 0);
  fd00[0] = 0xfd;
  fd00[15] = 1;
  EXPECT_FALSE(is_loopback(fd00));
  EXPECT_FALSE(is_loopback(bytes{127, 0, 0}));  // neither 4 nor 16 bytes
  EXPECT_FALSE(is_loopback(bytes{}));
}

TEST(PeerAddress, UnmappedGivesTheIpv4AddressOfAMappedOne) {
  const auto mapped = v6({0xff, 0xff, 192, 168, 1, 7});
  const auto u = unmapped(mapped);
  EXPECT_EQ(bytes(u.begin(), u.end()), (bytes{192, 168, 1, 7}));
  const bytes plain4{192, 168, 1, 7};
  EXPECT_EQ(unmapped(plain4).size(), 4u);
  const auto other = v6({0xfe, 0xff, 192, 168, 1, 7});
  EXPECT_EQ(unmapped(other).size(), 16u);
}

std::vector<handshaking_peer> peers(std::initializer_list<std::pair<std::uint64_t, bytes>> l) {
  std::vector<handshaking_peer> v;
  for (const auto& [id, a] : l) v.push_back({id, a});
  return v;
}

const bytes k_a{10, 0, 0, 1};
const bytes k_b{10, 0, 0, 2};
const bytes k_c{10, 0, 0, 3};

TEST(HandshakeBudget, RoomLeftClosesNothing) {
  EXPECT_FALSE(handshake_to_evict({}, k_a, 16, 4).has_value());
  const auto open = peers({{1, k_a}, {2, k_b}, {3, k_a}});
  EXPECT_FALSE(handshake_to_evict(open, k_a, 16, 3).has_value());  // 2 from k_a: a third fits
  EXPECT_FALSE(handshake_to_evict(open, k_c, 4, 4).has_value());   // 3 open: a fourth fits
}

TEST(HandshakeBudget, AnAddressAtItsLimitClosesItsOwnOldest) {
  const auto open = peers({{1, k_b}, {2, k_a}, {3, k_a}, {4, k_b}, {5, k_a}});
  EXPECT_EQ(handshake_to_evict(open, k_a, 16, 3), std::optional<std::uint64_t>(2));
  EXPECT_EQ(handshake_to_evict(open, k_b, 16, 2), std::optional<std::uint64_t>(1));
  EXPECT_FALSE(handshake_to_evict(open, k_c, 16, 1).has_value());  // nothing from k_c yet
}

TEST(HandshakeBudget, AFullBudgetClosesTheOldestOfTheAddressThatHoldsMost) {
  const auto open = peers({{1, k_b}, {2, k_a}, {3, k_a}, {4, k_c}, {5, k_a}, {6, k_b}});
  // A newcomer from k_c (1 there, under its limit): k_a holds most, its oldest is 2, not the
  // oldest overall (1, from k_b).
  EXPECT_EQ(handshake_to_evict(open, k_c, 6, 4), std::optional<std::uint64_t>(2));
  // Equal holdings: the address whose oldest came first.
  const auto tie = peers({{7, k_c}, {8, k_b}, {9, k_b}, {10, k_c}});
  EXPECT_EQ(handshake_to_evict(tie, k_a, 4, 4), std::optional<std::uint64_t>(7));
}

TEST(HandshakeBudget, MappedAndPlainIpv4AreOneAddress) {
  const auto mapped = v6({0xff, 0xff, 10, 0, 0, 1});
  const auto u = unmapped(mapped);
  const auto open = peers({{1, k_a}, {2, k_b}});
  EXPECT_EQ(handshake_to_evict(open, u, 16, 1), std::optional<std::uint64_t>(1));
}

}  // namespace
}  // namespace knotstream::daemon
