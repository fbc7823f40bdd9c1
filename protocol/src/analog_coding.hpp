#pragma once
// The coded values of an ANALOG record (spec §4.23), shared by the version 1 and version 2 bodies.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "knotstream/core/result.hpp"

namespace knotstream::protocol::detail {

/// ANALOG codings (serialised): every one is a zstd frame of byte planes of the values in
/// channel-major order (all of channel 0's samples, then channel 1's, ...).
enum class analog_coding : std::uint8_t {
  float32 = 1,        ///< the float32 bits, 4 planes
  int16 = 2,          ///< integers in int16 range: per channel zigzag deltas mod 2^16, 2 planes
  uint16 = 3,         ///< integers in [0, 65535], likewise
  float32_delta = 4,  ///< the float32 bits: per channel zigzag deltas mod 2^32, 4 planes
};

struct coded_analog {
  analog_coding coding = analog_coding::float32;
  std::vector<std::uint8_t> frame;
};

/// The smallest applicable coding of `stored` (sample-major, `channels` ≥ 1 a sample).
coded_analog code_analog(std::span<const float> stored, std::size_t channels);

/// `value_count` values of `channels` a sample from a coded frame: both counts are bounded (1 to
/// k_max_analog_values, 1 to 65 535), and the frame's stated size checked, before anything is
/// allocated. Every coding gives the written float bits back exactly.
result<std::vector<float>> decode_analog(std::uint8_t coding, std::span<const std::uint8_t> frame,
                                         std::uint64_t value_count, std::size_t channels);

}  // namespace knotstream::protocol::detail
