#include "knotstream/packets/wire.hpp"

#include <array>
#include <cassert>

namespace knotstream::packets {

namespace {

constexpr std::array<std::uint32_t, 256> make_crc32_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

constexpr std::array<std::uint32_t, 256> k_crc32_table = make_crc32_table();

}  // namespace

bool known_msg_id(std::uint8_t id) {
  switch (static_cast<msg_id>(id)) {
    case msg_id::frame:
    case msg_id::identify:
    case msg_id::start:
    case msg_id::stop:
    case msg_id::set_rate:
    case msg_id::status:
    case msg_id::ack:
    case msg_id::error:
    case msg_id::identify_reply:
    case msg_id::status_reply:
      return true;
  }
  return false;
}

std::size_t marker_bytes(encoding e) {
  switch (e) {
    case encoding::int32_centi_mm:
    case encoding::float32_mm:
      return 13;
    case encoding::int24_centi_mm:
      return 10;
  }
  return 0;
}

std::size_t frame_packet_size(std::size_t markers, encoding e) {
  return k_overhead + k_frame_header_size + markers * marker_bytes(e);
}

std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (std::uint8_t b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (std::uint16_t(b) << 8));
    for (int k = 0; k < 8; ++k) {
      crc = (crc & 0x8000u) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021u)
                            : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc) {
  std::uint32_t c = ~crc;
  for (std::uint8_t b : bytes) c = k_crc32_table[(c ^ b) & 0xFFu] ^ (c >> 8);
  return ~c;
}

void append_packet(std::vector<std::uint8_t>& out, msg_id id, std::uint8_t seq,
                   std::span<const std::uint8_t> payload) {
  assert(payload.size() <= k_max_payload);
  const std::size_t start = out.size();
  const auto len = static_cast<std::uint16_t>(payload.size());
  out.push_back(k_sync0);
  out.push_back(k_sync1);
  out.push_back(static_cast<std::uint8_t>(id));
  out.push_back(seq);
  out.push_back(static_cast<std::uint8_t>(len & 0xFF));
  out.push_back(static_cast<std::uint8_t>(len >> 8));
  const std::uint16_t hcrc = crc16_ccitt(std::span(out).subspan(start, 6));
  out.push_back(static_cast<std::uint8_t>(hcrc & 0xFF));
  out.push_back(static_cast<std::uint8_t>(hcrc >> 8));
  out.insert(out.end(), payload.begin(), payload.end());
  const std::uint32_t crc = crc32(std::span(out).subspan(start));
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
}

}  // namespace knotstream::packets
