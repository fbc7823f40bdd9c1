#pragma once
// One zstd frame holding a block of stated size: the one way the protocol compresses a block (the
// version 2 label list and GAP lists, PARAMETERS, ANALOG) and takes one back from hostile bytes.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "knotstream/core/result.hpp"

namespace knotstream::protocol::detail {

/// PARAMETERS sections are small (a few KiB) and written once: the highest level.
inline constexpr int k_parameters_zstd_level = 19;

/// One zstd frame of `plain` at `level`, its content size in the frame header. Throws
/// std::bad_alloc when zstd cannot allocate.
std::vector<std::uint8_t> zstd_compress(std::span<const std::uint8_t> plain, int level);

/// The content of `frame`, which must be exactly one zstd frame whose header states `size` bytes
/// and which gives that many. `size` is a claim the caller has already bounded: nothing is
/// allocated before the frame header agrees with it. Errors name `what`.
result<std::vector<std::uint8_t>> zstd_decompress_exact(std::span<const std::uint8_t> frame, std::uint64_t size,
                                                        const std::string& what);

}  // namespace knotstream::protocol::detail
