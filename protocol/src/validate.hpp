#pragma once
// Field rules shared by the encoder (refuse to write) and the parser (refuse to read).

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol::detail {

/// The semantic constraints of spec §4 on an already structured message.
result<void> validate_fields(const message& m);

}  // namespace knotstream::protocol::detail
