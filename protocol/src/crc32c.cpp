#include "knotstream/protocol/crc32c.hpp"

#include <array>

namespace knotstream::protocol {
namespace {

// Reflected Castagnoli polynomial (RFC 3720 §B.4). Slicing-by-8 tables, built at compile time:
// the per-byte table is the classic one; tables 1..7 advance a byte through 1..7 more zeros so
// eight input bytes are folded per step.
constexpr std::uint32_t k_poly = 0x82F63B78u;

using table_set = std::array<std::array<std::uint32_t, 256>, 8>;

constexpr table_set make_tables() {
  table_set t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ k_poly : c >> 1;
    t[0][i] = c;
  }
  for (std::size_t s = 1; s < 8; ++s)
    for (std::uint32_t i = 0; i < 256; ++i) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
  return t;
}

constexpr table_set k_tables = make_tables();

}  // namespace

std::uint32_t crc32c(std::span<const std::uint8_t> data, std::uint32_t crc) noexcept {
  std::uint32_t c = ~crc;
  const std::uint8_t* p = data.data();
  std::size_t n = data.size();
  while (n >= 8) {
    const std::uint32_t lo = c ^ (std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 |
                                  std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24);
    c = k_tables[7][lo & 0xFFu] ^ k_tables[6][(lo >> 8) & 0xFFu] ^ k_tables[5][(lo >> 16) & 0xFFu] ^
        k_tables[4][lo >> 24] ^ k_tables[3][p[4]] ^ k_tables[2][p[5]] ^ k_tables[1][p[6]] ^
        k_tables[0][p[7]];
    p += 8;
    n -= 8;
  }
  while (n--) c = (c >> 8) ^ k_tables[0][(c ^ *p++) & 0xFFu];
  return ~c;
}

}  // namespace knotstream::protocol
