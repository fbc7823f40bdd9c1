#include "analog_coding.hpp"

#include <bit>
#include <cmath>

#include "knotstream/protocol/records.hpp"
#include "zstd_frame.hpp"

namespace knotstream::protocol::detail {
namespace {

// Analog records are written offline (`knotstream compress`). On the analog sets of the c3d.org
// samples (4.06 M values, every coding tried) level 9 gives 1.244 bytes a value at 3.2 M values/s;
// 12 is 0.7 % smaller at 1.9 M/s, 19 15 % smaller at 0.4 M/s (24 s for 10 min of 16 channels at
// 1 kHz), 3 4 % larger at 7.6 M/s.
constexpr int k_analog_zstd_level = 9;

// Byte k of every word goes to plane k: the high bytes of slowly varying numbers repeat, and zstd
// folds planes of repeats far better than interleaved words.
template <class Word>
std::vector<std::uint8_t> to_planes(const std::vector<Word>& words) {
  constexpr std::size_t k = sizeof(Word);
  std::vector<std::uint8_t> out(words.size() * k);
  for (std::size_t i = 0; i < words.size(); ++i)
    for (std::size_t b = 0; b < k; ++b) out[b * words.size() + i] = static_cast<std::uint8_t>(words[i] >> (8 * b));
  return out;
}

// Word i from byte i of each plane.
template <class Word>
Word from_planes(const std::vector<std::uint8_t>& planes, std::size_t i) {
  constexpr std::size_t k = sizeof(Word);
  const std::size_t n = planes.size() / k;
  Word w = 0;
  for (std::size_t b = 0; b < k; ++b) w = static_cast<Word>(w | Word(planes[b * n + i]) << (8 * b));
  return w;
}

// The 16-bit pattern of each value when every value is an integer of the range [lo, hi] that the
// float holds exactly (so -0, NaN, fractions and out-of-range numbers rule the coding out).
bool as_words(std::span<const float> stored, long lo, long hi, std::vector<std::uint16_t>& words) {
  words.resize(stored.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const float f = stored[i];
    if (!(f >= float(lo) && f <= float(hi))) return false;
    const long v = std::lround(f);
    if (std::bit_cast<std::uint32_t>(float(v)) != std::bit_cast<std::uint32_t>(f)) return false;
    words[i] = static_cast<std::uint16_t>(v);
  }
  return true;
}

// Per channel deltas mod 2^16, the first of each channel from 0 (decode_analog sums them back).
void delta_code(std::vector<std::uint16_t>& words, std::size_t channels) {
  std::vector<std::uint16_t> prev(channels, 0);
  for (std::size_t i = 0; i < words.size(); ++i) {
    std::uint16_t& p = prev[i % channels];
    const std::uint16_t w = words[i];
    words[i] = static_cast<std::uint16_t>(w - p);
    p = w;
  }
}

}  // namespace

coded_analog code_analog(std::span<const float> stored, std::size_t channels) {
  coded_analog best;
  std::vector<std::uint32_t> bits(stored.size());
  for (std::size_t i = 0; i < stored.size(); ++i) bits[i] = std::bit_cast<std::uint32_t>(stored[i]);
  best.frame = zstd_compress(to_planes(bits), k_analog_zstd_level);
  const auto try_words = [&](analog_coding coding, long lo, long hi) {
    std::vector<std::uint16_t> words;
    if (!as_words(stored, lo, hi, words)) return;
    delta_code(words, channels);
    auto frame = zstd_compress(to_planes(words), k_analog_zstd_level);
    if (frame.size() < best.frame.size()) best = {coding, std::move(frame)};
  };
  try_words(analog_coding::int16, -32768, 32767);
  try_words(analog_coding::uint16, 0, 65535);
  return best;
}

result<std::vector<float>> decode_analog(std::uint8_t coding, std::span<const std::uint8_t> frame,
                                         std::uint64_t value_count, std::size_t channels) {
  if (value_count == 0 || value_count > k_max_analog_values) return make_error("analog value count outside [1, 16 Mi]");
  if (channels == 0 || channels > 65535) return make_error("analog channel count outside [1, 65535]");
  std::vector<float> out;
  switch (static_cast<analog_coding>(coding)) {
    case analog_coding::float32: {
      const auto plain = zstd_decompress_exact(frame, value_count * 4, "ANALOG values");
      if (!plain) return plain.err();
      out.resize(static_cast<std::size_t>(value_count));
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = std::bit_cast<float>(from_planes<std::uint32_t>(*plain, i));
      return out;
    }
    case analog_coding::int16:
    case analog_coding::uint16: {
      const auto plain = zstd_decompress_exact(frame, value_count * 2, "ANALOG values");
      if (!plain) return plain.err();
      const bool is_signed = static_cast<analog_coding>(coding) == analog_coding::int16;
      out.resize(static_cast<std::size_t>(value_count));
      std::vector<std::uint16_t> prev(channels, 0);
      for (std::size_t i = 0; i < out.size(); ++i) {
        std::uint16_t& p = prev[i % channels];
        p = static_cast<std::uint16_t>(p + from_planes<std::uint16_t>(*plain, i));
        out[i] = is_signed ? float(static_cast<std::int16_t>(p)) : float(p);
      }
      return out;
    }
  }
  return make_error("unknown ANALOG coding " + std::to_string(coding));
}

}  // namespace knotstream::protocol::detail
