#include "knotstream/daemon/peer_address.hpp"

#include <algorithm>
#include <array>
#include <map>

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

std::optional<std::uint64_t> handshake_to_evict(std::span<const handshaking_peer> open,
                                                std::span<const std::uint8_t> address, std::uint32_t max_total,
                                                std::uint32_t max_per_address) {
  const auto same = [](std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end());
  };
  std::size_t from_it = 0;
  const handshaking_peer* its_oldest = nullptr;
  for (const auto& p : open) {
    if (!same(p.address, address)) continue;
    if (from_it++ == 0) its_oldest = &p;
  }
  if (its_oldest != nullptr && from_it >= max_per_address) return its_oldest->id;
  if (open.size() < max_total || open.empty()) return std::nullopt;
  // The address with the most; among equals the one whose oldest came first (open is oldest first).
  std::map<std::vector<std::uint8_t>, std::pair<std::size_t, const handshaking_peer*>> by_address;
  for (const auto& p : open) {
    auto& [n, oldest] = by_address[p.address];
    if (n++ == 0) oldest = &p;
  }
  const handshaking_peer* victim = nullptr;
  std::size_t most = 0;
  for (const auto& [a, v] : by_address) {
    if (v.first > most || (v.first == most && v.second < victim)) {
      most = v.first;
      victim = v.second;
    }
  }
  return victim->id;
}

}  // namespace knotstream::daemon
