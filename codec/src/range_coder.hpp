#pragma once
// Adaptive binary range coder (integer arithmetic only, so identical on every machine) and the
// binarisations the stream codec uses. Encoder and decoder share one set of templates
// (`RC::encoding` selects the direction), so the two cannot drift apart.
//
// The coder is the carry-propagating "low/range/cache" design (32-bit range, 64-bit low). Two
// savings matter for 100 ms batches: the always-zero first byte is not written, and the flush
// picks the value with the most trailing zero bytes inside the final interval and drops those
// bytes (the decoder reads zeros past the end).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace knotstream::codec::detail {

inline constexpr unsigned k_prob_bits = 12;
inline constexpr std::uint32_t k_prob_one = 1u << k_prob_bits;
inline constexpr unsigned k_adapt_shift = 4;
inline constexpr std::uint32_t k_top = 1u << 24;

/// Probability that the next bit is 0, in 1/4096.
struct bit_model {
  std::uint16_t p = k_prob_one / 2;
};

class rc_encoder {
 public:
  static constexpr bool encoding = true;
  explicit rc_encoder(std::vector<std::uint8_t>& out) : out_(out) {}

  [[gnu::always_inline]] void bit(bit_model& m, unsigned& b) {
    const std::uint32_t bound = (range_ >> k_prob_bits) * m.p;
    if (b == 0) {
      range_ = bound;
      m.p = std::uint16_t(m.p + ((k_prob_one - m.p) >> k_adapt_shift));
    } else {
      low_ += bound;
      range_ -= bound;
      m.p = std::uint16_t(m.p - (m.p >> k_adapt_shift));
    }
    if (range_ < k_top) [[unlikely]] normalize();
  }
  /// A modelled bit that only feeds arithmetic, never control flow (see rc_decoder::data_bit).
  [[gnu::always_inline]] void data_bit(bit_model& m, unsigned& b) { bit(m, b); }
  [[gnu::always_inline]] void direct(unsigned& b) {
    range_ >>= 1;
    if (b) low_ += range_;
    if (range_ < k_top) [[unlikely]] normalize();
  }
  /// Terminate; after this the encoder must not be used.
  void finish() {
    // Choose the value in [low, low + range) with the most trailing zero bits.
    const std::uint64_t hi = low_ + range_ - 1;
    std::uint64_t v = low_;
    for (int bits = 40; bits >= 0; --bits) {
      const std::uint64_t mask = (std::uint64_t(1) << bits) - 1;
      const std::uint64_t c = (low_ + mask) & ~mask;
      if (c >= low_ && c <= hi) {
        v = c;
        break;
      }
    }
    low_ = v;
    for (int i = 0; i < 5; ++i) shift_low();
    while (!out_.empty() && out_.size() > start_ && out_.back() == 0) out_.pop_back();
  }
  void set_start(std::size_t start) { start_ = start; }

 private:
  [[gnu::noinline]] void normalize() {
    while (range_ < k_top) {
      range_ <<= 8;
      shift_low();
    }
  }
  void shift_low() {
    if (std::uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const auto carry = std::uint8_t(low_ >> 32);
      std::uint8_t temp = cache_;
      do {
        if (!first_) out_.push_back(std::uint8_t(temp + carry));
        first_ = false;
        temp = 0xFF;
      } while (--cache_size_ != 0);
      cache_ = std::uint8_t(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00FFFFFFu) << 8;
  }

  std::vector<std::uint8_t>& out_;
  std::size_t start_ = 0;
  std::uint64_t low_ = 0;
  std::uint32_t range_ = 0xFFFFFFFFu;
  std::uint8_t cache_ = 0;
  std::uint64_t cache_size_ = 1;
  bool first_ = true;
};

class rc_decoder {
 public:
  static constexpr bool encoding = false;
  explicit rc_decoder(std::span<const std::uint8_t> in) : data_(in.data()), size_(in.size()) {
    for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | next();
  }
  // Everything inlines (no call takes the coder's address), so a local copy of the coder (see
  // code_channel) keeps its state in registers.
  [[gnu::always_inline]] void bit(bit_model& m, unsigned& b) {
    const std::uint32_t bound = (range_ >> k_prob_bits) * m.p;
    if (code_ < bound) {
      range_ = bound;
      m.p = std::uint16_t(m.p + ((k_prob_one - m.p) >> k_adapt_shift));
      b = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      m.p = std::uint16_t(m.p - (m.p >> k_adapt_shift));
      b = 1;
    }
    normalize();
  }
  /// bit() without a branch on the decoded value, for bits that only feed arithmetic (signs,
  /// mantissa bits): they are coin tosses for the branch predictor, and nothing downstream
  /// branches on them. Same arithmetic as bit(), so the same stream.
  [[gnu::always_inline]] void data_bit(bit_model& m, unsigned& b) {
    const std::uint32_t bound = (range_ >> k_prob_bits) * m.p;
    const auto one = std::uint32_t(code_ >= bound);
    const std::uint32_t mask = 0u - one;
    const std::uint32_t p = m.p;
    const std::uint32_t up = p + ((k_prob_one - p) >> k_adapt_shift), down = p - (p >> k_adapt_shift);
    code_ -= bound & mask;
    range_ = bound ^ ((bound ^ (range_ - bound)) & mask);
    m.p = std::uint16_t(up ^ ((up ^ down) & mask));
    b = one;
    normalize();
  }
  [[gnu::always_inline]] void direct(unsigned& b) {
    // A plain bit is a coin toss for the branch predictor: decide it without a branch.
    range_ >>= 1;
    const auto below = unsigned(std::uint64_t(std::int64_t(code_) - std::int64_t(range_)) >> 63);
    b = below ^ 1u;
    code_ -= range_ & (below - 1u);
    normalize();
  }

 private:
  [[gnu::always_inline]] void normalize() {
    while (range_ < k_top) [[unlikely]] {
      range_ <<= 8;
      code_ = (code_ << 8) | next();
    }
  }
  [[gnu::always_inline]] std::uint32_t next() {
    const std::uint32_t b = pos_ < size_ ? data_[pos_] : 0u;  // zeros past the end
    ++pos_;
    return b;
  }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::uint32_t code_ = 0;
  std::uint32_t range_ = 0xFFFFFFFFu;
};

/// Adaptive Exp-Golomb-style code for unsigned integers: the class (bit length of v+1, minus 1)
/// in unary with one model per position, then the two leading mantissa bits modelled per class,
/// the rest sent as plain bits.
inline constexpr unsigned k_max_class = 62;
struct uint_model {
  std::array<bit_model, 24> prefix{};
  std::array<std::array<bit_model, 3>, 24> lead{};
};

template <class RC>
[[gnu::always_inline]] inline bool code_uint(RC& rc, uint_model& m, std::uint64_t& v) {
  unsigned cls = 0;
  if constexpr (RC::encoding) {
    const std::uint64_t w = v + 1;
    cls = unsigned(63 - __builtin_clzll(w));
    for (unsigned i = 0; i < cls; ++i) {
      unsigned one = 1;
      rc.bit(m.prefix[i < 23 ? i : 23], one);
    }
    if (cls < k_max_class) {
      unsigned zero = 0;
      rc.bit(m.prefix[cls < 23 ? cls : 23], zero);
    }
  } else {
    for (;;) {
      unsigned b = 0;
      rc.bit(m.prefix[cls < 23 ? cls : 23], b);
      if (b == 0) break;
      if (++cls == k_max_class) break;
    }
  }
  // Mantissa: cls bits below the leading one, most significant first.
  std::uint64_t w = RC::encoding ? v + 1 : 1;
  std::uint64_t acc = 1;
  const auto& ctx_row = cls < 24 ? cls : 23;
  for (unsigned i = 0; i < cls; ++i) {
    const unsigned shift = cls - 1 - i;
    unsigned b = RC::encoding ? unsigned((w >> shift) & 1u) : 0u;
    if (i == 0) {
      rc.data_bit(m.lead[ctx_row][0], b);
    } else if (i == 1) {
      rc.data_bit(m.lead[ctx_row][1 + unsigned(acc & 1u)], b);
    } else {
      rc.direct(b);
    }
    acc = (acc << 1) | b;
  }
  if constexpr (!RC::encoding) v = acc - 1;
  return true;
}

/// Signed integer: a zero flag (caller-chosen model), then sign and magnitude - 1.
struct int_model {
  std::array<bit_model, 4> zero{};
  bit_model sign{};
  uint_model magnitude{};
};
/// The zero flags and sign of an int_model alone, for contexts that choose them apart from the
/// magnitude model.
struct int_flags_model {
  std::array<bit_model, 4> zero{};
  bit_model sign{};
};

template <class RC>
[[gnu::always_inline]] inline void code_int(RC& rc, std::array<bit_model, 4>& zero, bit_model& sign,
                                            uint_model& magnitude, unsigned zero_ctx, std::int64_t& v) {
  unsigned nz = RC::encoding ? unsigned(v != 0) : 0u;
  rc.bit(zero[zero_ctx & 3u], nz);
  if (!nz) {
    if constexpr (!RC::encoding) v = 0;
    return;
  }
  unsigned neg = RC::encoding ? unsigned(v < 0) : 0u;
  rc.data_bit(sign, neg);
  std::uint64_t mag = 0;
  if constexpr (RC::encoding) mag = (v < 0 ? std::uint64_t(0) - std::uint64_t(v) : std::uint64_t(v)) - 1;
  code_uint(rc, magnitude, mag);
  if constexpr (!RC::encoding) {
    const std::uint64_t full = mag + 1;
    v = neg ? -std::int64_t(full & 0x7FFFFFFFFFFFFFFFull) : std::int64_t(full & 0x7FFFFFFFFFFFFFFFull);
  }
}
template <class RC>
[[gnu::always_inline]] inline void code_int(RC& rc, int_model& m, unsigned zero_ctx, std::int64_t& v) {
  code_int(rc, m.zero, m.sign, m.magnitude, zero_ctx, v);
}

// Plain (not entropy-coded) LEB128 varints, for headers and sync points.
inline void put_varint(std::vector<std::uint8_t>& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(std::uint8_t(v | 0x80));
    v >>= 7;
  }
  out.push_back(std::uint8_t(v));
}
inline std::uint64_t zigzag(std::int64_t v) {
  return (std::uint64_t(v) << 1) ^ std::uint64_t(v >> 63);
}
inline std::int64_t unzigzag(std::uint64_t v) {
  return std::int64_t(v >> 1) ^ -std::int64_t(v & 1);
}
/// Reads a varint at `pos`; false on truncation or more than 10 bytes.
inline bool get_varint(std::span<const std::uint8_t> in, std::size_t& pos, std::uint64_t& v) {
  v = 0;
  for (unsigned i = 0; i < 10; ++i) {
    if (pos >= in.size()) return false;
    const std::uint8_t b = in[pos++];
    v |= std::uint64_t(b & 0x7F) << (7 * i);
    if ((b & 0x80) == 0) return true;
  }
  return false;
}

}  // namespace knotstream::codec::detail
