#pragma once
// Helpers shared by the protocol tests: hex literals and decoding under every split.

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::protocol::test {

/// Bytes from hex text; spaces, newlines and '|' separators are ignored.
inline std::vector<std::uint8_t> hex(std::string_view text) {
  std::vector<std::uint8_t> out;
  int hi = -1;
  for (char c : text) {
    int v = -1;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    else continue;
    if (hi < 0) {
      hi = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(hi * 16 + v));
      hi = -1;
    }
  }
  EXPECT_EQ(hi, -1) << "odd number of hex digits";
  return out;
}

inline std::vector<std::uint8_t> concat(std::initializer_list<std::vector<std::uint8_t>> parts) {
  std::vector<std::uint8_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

/// Everything a decoder made of one input.
struct decoded {
  std::vector<record> records;
  std::optional<error> failure;
  std::size_t buffered = 0;
  friend bool operator==(const decoded& a, const decoded& b) {
    const bool fail_eq = a.failure.has_value() == b.failure.has_value() &&
                         (!a.failure || (a.failure->message == b.failure->message &&
                                         a.failure->offset == b.failure->offset));
    return a.records == b.records && fail_eq && a.buffered == b.buffered;
  }
};

/// Decode `bytes` fed in pieces: split at the given cut points (sorted offsets).
inline decoded decode_split(std::span<const std::uint8_t> bytes, const std::vector<std::size_t>& cuts,
                            decoder_options options) {
  record_decoder d(options);
  decoded r;
  std::size_t at = 0;
  for (std::size_t cut : cuts) {
    (void)d.feed(bytes.subspan(at, cut - at), r.records);
    at = cut;
  }
  (void)d.feed(bytes.subspan(at), r.records);
  r.failure = d.failure();
  r.buffered = d.buffered();
  return r;
}

inline decoded decode_whole(std::span<const std::uint8_t> bytes, decoder_options options = {}) {
  return decode_split(bytes, {}, options);
}

/// Decode whole, byte by byte, and split in two at every position; all must agree. Returns the
/// whole-input result.
inline decoded decode_every_way(std::span<const std::uint8_t> bytes, decoder_options options = {}) {
  const decoded whole = decode_whole(bytes, options);
  std::vector<std::size_t> every;
  for (std::size_t i = 1; i < bytes.size(); ++i) every.push_back(i);
  EXPECT_TRUE(decode_split(bytes, every, options) == whole) << "byte-by-byte differs";
  for (std::size_t i = 0; i <= bytes.size(); ++i) {
    const decoded split = decode_split(bytes, {i}, options);
    EXPECT_TRUE(split == whole) << "split at " << i << " differs";
    if (!(split == whole)) break;
  }
  return whole;
}

}  // namespace knotstream::protocol::test
