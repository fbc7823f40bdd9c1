#include "knotstream/packets/packet_decoder.hpp"

#include <cstring>

namespace knotstream::packets {

void packet_decoder::feed(std::span<const std::uint8_t> bytes) {
  stats_.bytes_in += bytes.size();
  // Compact only when the consumed prefix dominates, so a stream of small chunks stays O(n).
  if (pos_ > 0 && (pos_ == buf_.size() || pos_ >= 4096)) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos_));
    pos_ = 0;
  }
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
}

std::optional<packet> packet_decoder::next() {
  const std::uint8_t* data = buf_.data();
  const std::size_t size = buf_.size();
  while (pos_ < size) {
    // Find the next candidate sync word.
    const void* hit = std::memchr(data + pos_, k_sync0, size - pos_);
    if (hit == nullptr) {
      stats_.bytes_skipped += size - pos_;
      pos_ = size;
      return std::nullopt;
    }
    const auto at = static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - data);
    stats_.bytes_skipped += at - pos_;
    pos_ = at;
    if (size - at < 2) return std::nullopt;  // a lone A5 at the end: wait for the next byte
    if (data[at + 1] != k_sync1) {
      ++stats_.bytes_skipped;
      ++pos_;
      continue;
    }
    if (size - at < k_header_size) return std::nullopt;
    const std::uint8_t* h = data + at;
    const std::size_t len = std::size_t(h[4]) | (std::size_t(h[5]) << 8);
    const std::uint16_t hcrc = static_cast<std::uint16_t>(h[6] | (h[7] << 8));
    if (len > k_max_payload || crc16_ccitt(std::span(h, 6)) != hcrc) {
      ++stats_.header_errors;
      ++stats_.bytes_skipped;
      ++pos_;
      continue;
    }
    const std::size_t total = k_overhead + len;
    if (size - at < total) return std::nullopt;
    const std::uint8_t* t = h + k_header_size + len;
    const std::uint32_t crc = std::uint32_t(t[0]) | (std::uint32_t(t[1]) << 8) |
                              (std::uint32_t(t[2]) << 16) | (std::uint32_t(t[3]) << 24);
    pos_ = at + total;
    if (crc32(std::span(h, k_header_size + len)) != crc) {
      ++stats_.crc_failures;
      stats_.bytes_rejected += total;
      continue;
    }
    if (!known_msg_id(h[2])) {
      ++stats_.unknown_messages;
      continue;
    }
    ++stats_.packets;
    return packet{static_cast<msg_id>(h[2]), h[3], std::span(h + k_header_size, len)};
  }
  return std::nullopt;
}

void packet_decoder::discard_partial() {
  stats_.bytes_discarded += buf_.size() - pos_;
  buf_.clear();
  pos_ = 0;
}

}  // namespace knotstream::packets
