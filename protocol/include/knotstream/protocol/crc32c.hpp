#pragma once
/// \file
/// CRC-32C (Castagnoli), as every record and the recording file header carry it (spec §3.2).

#include <cstdint>
#include <span>

namespace knotstream::protocol {

/// Continue a CRC-32C over `data`. Start with crc = 0; the result of one call can be passed as
/// `crc` to the next to checksum discontiguous pieces. Pure, thread-safe, never throws.
std::uint32_t crc32c(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

}  // namespace knotstream::protocol
