#pragma once
// The version 1 body layouts (spec §4), shared by the version 1 encoder and by the version 2
// encoder for the records whose bodies version 2 keeps (connection records, STATS, unknown).

#include "bytes_io.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol::detail {

/// Append the version 1 body of `m` (fields already validated).
void write_body_v1(byte_writer& w, const message& m);

}  // namespace knotstream::protocol::detail
