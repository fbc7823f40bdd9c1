#include "analog_coding.hpp"

#include <bit>
#include <cmath>
#include <type_traits>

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

// Channel-major order: a channel's samples side by side, where they resemble each other (on the
// corpus's analog data, 15 % fewer bytes than sample-major).
template <class Word>
std::vector<Word> channel_major(const std::vector<Word>& sample_major, std::size_t channels) {
  const std::size_t samples = sample_major.size() / channels;
  std::vector<Word> out(sample_major.size());
  for (std::size_t s = 0; s < samples; ++s)
    for (std::size_t c = 0; c < channels; ++c) out[c * samples + s] = sample_major[s * channels + c];
  return out;
}

// Each channel's first word from 0, each next one as its difference from the previous, mod 2^n,
// zigzagged (small steps either way become small words). In place, channel-major.
template <class Word>
void delta_code(std::vector<Word>& words, std::size_t channels) {
  using Signed = std::make_signed_t<Word>;
  constexpr int bits = 8 * sizeof(Word);
  const std::size_t samples = words.size() / channels;
  for (std::size_t c = 0; c < channels; ++c) {
    Word prev = 0;
    for (std::size_t s = 0; s < samples; ++s) {
      Word& w = words[c * samples + s];
      const auto d = static_cast<Signed>(static_cast<Word>(w - prev));
      prev = w;
      w = static_cast<Word>(static_cast<Word>(d) << 1) ^ static_cast<Word>(d >> (bits - 1));
    }
  }
}

// The inverse of delta_code, back to sample-major order: value s * channels + c.
template <class Word>
std::vector<Word> delta_decode(const std::vector<std::uint8_t>& planes, std::size_t value_count,
                               std::size_t channels) {
  const std::size_t samples = value_count / channels;
  std::vector<Word> out(value_count);
  for (std::size_t c = 0; c < channels; ++c) {
    Word prev = 0;
    for (std::size_t s = 0; s < samples; ++s) {
      const Word z = from_planes<Word>(planes, c * samples + s);
      const Word d = static_cast<Word>((z >> 1) ^ static_cast<Word>(-static_cast<Word>(z & 1)));
      prev = static_cast<Word>(prev + d);
      out[s * channels + c] = prev;
    }
  }
  return out;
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

}  // namespace

coded_analog code_analog(std::span<const float> stored, std::size_t channels) {
  // Every applicable coding is tried and the smallest kept: which wins depends on the signal
  // (a smooth force plate takes deltas, a noisy EMG may not).
  std::vector<std::uint32_t> bits(stored.size());
  for (std::size_t i = 0; i < stored.size(); ++i) bits[i] = std::bit_cast<std::uint32_t>(stored[i]);
  bits = channel_major(bits, channels);
  coded_analog best{analog_coding::float32, zstd_compress(to_planes(bits), k_analog_zstd_level)};
  const auto keep = [&](analog_coding coding, std::vector<std::uint8_t> frame) {
    if (frame.size() < best.frame.size()) best = {coding, std::move(frame)};
  };
  delta_code(bits, channels);
  keep(analog_coding::float32_delta, zstd_compress(to_planes(bits), k_analog_zstd_level));
  const auto try_words = [&](analog_coding coding, long lo, long hi) {
    std::vector<std::uint16_t> words;
    if (!as_words(stored, lo, hi, words)) return;
    words = channel_major(words, channels);
    delta_code(words, channels);
    keep(coding, zstd_compress(to_planes(words), k_analog_zstd_level));
  };
  try_words(analog_coding::int16, -32768, 32767);
  try_words(analog_coding::uint16, 0, 65535);
  return best;
}

result<std::vector<float>> decode_analog(std::uint8_t coding, std::span<const std::uint8_t> frame,
                                         std::uint64_t value_count, std::size_t channels) {
  if (value_count == 0 || value_count > k_max_analog_values) return make_error("analog value count outside [1, 16 Mi]");
  if (channels == 0 || channels > 65535) return make_error("analog channel count outside [1, 65535]");
  if (value_count % channels != 0) return make_error("analog value count not a multiple of the channel count");
  const auto n = static_cast<std::size_t>(value_count);
  const std::size_t samples = n / channels;
  std::vector<float> out(n);
  switch (static_cast<analog_coding>(coding)) {
    case analog_coding::float32: {
      const auto plain = zstd_decompress_exact(frame, value_count * 4, "ANALOG values");
      if (!plain) return plain.err();
      for (std::size_t c = 0; c < channels; ++c)
        for (std::size_t s = 0; s < samples; ++s)
          out[s * channels + c] = std::bit_cast<float>(from_planes<std::uint32_t>(*plain, c * samples + s));
      return out;
    }
    case analog_coding::float32_delta: {
      const auto plain = zstd_decompress_exact(frame, value_count * 4, "ANALOG values");
      if (!plain) return plain.err();
      const auto words = delta_decode<std::uint32_t>(*plain, n, channels);
      for (std::size_t i = 0; i < n; ++i) out[i] = std::bit_cast<float>(words[i]);
      return out;
    }
    case analog_coding::int16:
    case analog_coding::uint16: {
      const auto plain = zstd_decompress_exact(frame, value_count * 2, "ANALOG values");
      if (!plain) return plain.err();
      const bool is_signed = static_cast<analog_coding>(coding) == analog_coding::int16;
      const auto words = delta_decode<std::uint16_t>(*plain, n, channels);
      for (std::size_t i = 0; i < n; ++i) out[i] = is_signed ? float(static_cast<std::int16_t>(words[i])) : float(words[i]);
      return out;
    }
  }
  return make_error("unknown ANALOG coding " + std::to_string(coding));
}

}  // namespace knotstream::protocol::detail
