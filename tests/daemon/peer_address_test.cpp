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

}  // namespace
}  // namespace knotstream::daemon
