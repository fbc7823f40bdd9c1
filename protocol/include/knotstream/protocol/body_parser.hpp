#pragma once
/// \file
/// Parsing one record body (spec §4), with every field validated. Pure.

#include <cstdint>
#include <span>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol {

/// Parse the body of a record of wire type `type`. An unknown type gives an unknown_record
/// holding a copy of the body. Errors carry the byte offset within the body. Never throws
/// except std::bad_alloc; allocates only after checking each length against the body size.
result<message> parse_body(std::uint16_t type, std::span<const std::uint8_t> body);

}  // namespace knotstream::protocol
