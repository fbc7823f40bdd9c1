#pragma once
// Little-endian field writer and bounds-checked reader used by the encoder and the parser.

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace knotstream::protocol::detail {

class byte_writer {
 public:
  explicit byte_writer(std::vector<std::uint8_t>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { put_le(v, 2); }
  void u32(std::uint32_t v) { put_le(v, 4); }
  void u64(std::uint64_t v) { put_le(v, 8); }
  void i64(std::int64_t v) { put_le(static_cast<std::uint64_t>(v), 8); }
  void f64(double v) { put_le(std::bit_cast<std::uint64_t>(v), 8); }
  void raw(std::span<const std::uint8_t> b) { out_.insert(out_.end(), b.begin(), b.end()); }
  void raw(std::string_view s) { out_.insert(out_.end(), s.begin(), s.end()); }
  // Callers have checked the lengths fit.
  void str8(std::string_view s) { u8(static_cast<std::uint8_t>(s.size())); raw(s); }
  void str16(std::string_view s) { u16(static_cast<std::uint16_t>(s.size())); raw(s); }
  void blob32(std::span<const std::uint8_t> b) { u32(static_cast<std::uint32_t>(b.size())); raw(b); }
  // Version 2: LEB128 unsigned varints (7 bits a byte, least significant first, high bit set on
  // every byte but the last) and ZigZag for signed values (docs/protocol.md §9.2).
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      out_.push_back(static_cast<std::uint8_t>(v | 0x80));
      v >>= 7;
    }
    out_.push_back(static_cast<std::uint8_t>(v));
  }
  void zigzag(std::int64_t v) {
    varint((static_cast<std::uint64_t>(v) << 1) ^ static_cast<std::uint64_t>(v >> 63));
  }
  void vstr(std::string_view s) { varint(s.size()); raw(s); }
  void vblob(std::span<const std::uint8_t> b) { varint(b.size()); raw(b); }

 private:
  void put_le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>& out_;
};

inline std::uint64_t load_le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= std::uint64_t(p[i]) << (8 * i);
  return v;
}

// Every read checks the remaining length first; on a short body it sets failed() and returns 0.
class byte_reader {
 public:
  explicit byte_reader(std::span<const std::uint8_t> b) : b_(b) {}
  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] std::size_t remaining() const { return b_.size() - pos_; }
  [[nodiscard]] bool at_end() const { return pos_ == b_.size(); }

  std::uint8_t u8() { return static_cast<std::uint8_t>(get(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(get(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(get(4)); }
  std::uint64_t u64() { return get(8); }
  std::int64_t i64() { return static_cast<std::int64_t>(get(8)); }
  double f64() { return std::bit_cast<double>(get(8)); }
  bool take(std::size_t n, std::span<const std::uint8_t>& out) {
    if (failed_ || remaining() < n) { failed_ = true; return false; }
    out = b_.subspan(pos_, n);
    pos_ += n;
    return true;
  }
  template <std::size_t N>
  void array(std::array<std::uint8_t, N>& a) {
    std::span<const std::uint8_t> s;
    if (take(N, s)) std::memcpy(a.data(), s.data(), N);
  }
  // Version 2 varints: at most 10 bytes, the tenth holding only the top bit; a longer or
  // non-minimal encoding (a trailing 0x00 byte after a continuation) is malformed, so every value
  // has exactly one encoding.
  std::uint64_t varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (failed_ || remaining() < 1) { failed_ = true; return 0; }
      const std::uint8_t b = b_[pos_++];
      if (shift == 63 && b > 1) { failed_ = true; return 0; }
      v |= std::uint64_t(b & 0x7F) << shift;
      if ((b & 0x80) == 0) {
        if (b == 0 && shift > 0) { failed_ = true; return 0; }
        return v;
      }
    }
    failed_ = true;
    return 0;
  }
  std::int64_t zigzag() {
    const std::uint64_t u = varint();
    return static_cast<std::int64_t>((u >> 1) ^ (~(u & 1) + 1));
  }
  void vstr(std::string& s, std::size_t max) {
    const std::uint64_t n = varint();
    if (n > max) { failed_ = true; return; }
    str(n, s);
  }
  void vblob(std::vector<std::uint8_t>& v) {
    const std::uint64_t n = varint();
    std::span<const std::uint8_t> s;
    if (n <= remaining() && take(static_cast<std::size_t>(n), s)) v.assign(s.begin(), s.end());
    else failed_ = true;
  }
  /// The rest of the body (a trailing opaque field).
  void rest(std::vector<std::uint8_t>& v) {
    std::span<const std::uint8_t> s;
    if (take(remaining(), s)) v.assign(s.begin(), s.end());
  }
  void rest(std::string& v) {
    std::span<const std::uint8_t> s;
    if (take(remaining(), s)) v.assign(reinterpret_cast<const char*>(s.data()), s.size());
  }
  // Length-prefixed reads: the length is checked against the remaining bytes before allocating.
  void str8(std::string& s) { str(get(1), s); }
  void str16(std::string& s) { str(get(2), s); }
  void blob32(std::vector<std::uint8_t>& v) {
    std::span<const std::uint8_t> s;
    if (take(static_cast<std::size_t>(get(4)), s)) v.assign(s.begin(), s.end());
  }

 private:
  void str(std::uint64_t n, std::string& s) {
    std::span<const std::uint8_t> b;
    if (take(static_cast<std::size_t>(n), b)) s.assign(reinterpret_cast<const char*>(b.data()), b.size());
  }
  std::uint64_t get(int n) {
    if (failed_ || remaining() < std::size_t(n)) { failed_ = true; return 0; }
    const std::uint64_t v = load_le(b_.data() + pos_, n);
    pos_ += std::size_t(n);
    return v;
  }
  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
  bool failed_ = false;
};

}  // namespace knotstream::protocol::detail
