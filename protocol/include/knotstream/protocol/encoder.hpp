#pragma once
/// \file
/// Encoding records to bytes (spec §3-4). Pure: appends to a caller's buffer, no I/O.

#include <cstdint>
#include <span>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol {

/// Append the 8-byte stream preamble ("KNST", framing version 1, reserved 0) to `out`.
void encode_preamble(std::vector<std::uint8_t>& out);

/// Append one complete record (header, body, CRC) for `m` to `out`.
///
/// Validates what the spec bounds (string and list lengths, proof sizes, finite floats, ranges,
/// body ≤ k_max_body_length); on error `out` is left as it was. An unknown_record is written
/// with its own type and body. Never throws except std::bad_alloc.
result<void> encode(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags = 0);

/// Append a record with a caller-built body: header, body, CRC. The body must be ≤ the limit.
result<void> encode_raw(std::uint16_t type, std::uint16_t flags, std::span<const std::uint8_t> body,
                        std::vector<std::uint8_t>& out);

/// Convenience: the bytes of one record.
result<std::vector<std::uint8_t>> encode_record(const message& m, std::uint16_t flags = 0);

}  // namespace knotstream::protocol
