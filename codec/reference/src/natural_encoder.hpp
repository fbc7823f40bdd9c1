#pragma once
// The offline and sync file formats' encoder (whole recordings only), behind compress_trajectory.
#include "knotstream/codec/compress.hpp"

namespace knotstream::codec::detail {

/// Run the paper's greedy (offline) or the sync baseline with knot values on the grid, prove the
/// bound with the decoder's arithmetic, and code the result as natural-kind payloads.
result<encoded_stream> compress_natural(const trajectory& t, const compress_options& options);

}  // namespace knotstream::codec::detail
