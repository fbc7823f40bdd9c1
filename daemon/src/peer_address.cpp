#include "knotstream/daemon/peer_address.hpp"

#include <algorithm>
#include <array>

namespace knotstream::daemon {

std::span<const std::uint8_t> unmapped(std::span<const std::uint8_t> address) noexcept {
  static constexpr std::array<std::uint8_t, 12> k_mapped_prefix{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
  if (address.size() == 16 && std::equal(k_mapped_prefix.begin(), k_mapped_prefix.end(), address.begin())) {
    return address.subspan(12);
  }
  return address;
}

bool is_loopback(std::span<const std::uint8_t> address) noexcept {
  const auto a = unmapped(address);
  if (a.size() == 4) return a[0] == 127;
  if (a.size() == 16) return std::all_of(a.begin(), a.end() - 1, [](std::uint8_t b) { return b == 0; }) && a[15] == 1;
  return false;
}

}  // namespace knotstream::daemon
