#pragma once
// The version 1 body layouts (spec §4), shared by the version 1 encoder and by the version 2
// encoder for the records whose bodies version 2 keeps (connection records, STATS, unknown).

#include "bytes_io.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol::detail {

/// Call f(count, entry) for each run of equal neighbouring entries of a channel table, in order
/// (§4.12.1: writers merge equal neighbours into one run).
template <class F>
void for_each_channel_run(const std::vector<channel_info>& channels, F f) {
  for (std::size_t i = 0; i < channels.size();) {
    std::size_t j = i + 1;
    while (j < channels.size() && channels[j] == channels[i]) ++j;
    f(j - i, channels[i]);
    i = j;
  }
}

/// Append the version 1 body of `m` (fields already validated).
void write_body_v1(byte_writer& w, const message& m);

}  // namespace knotstream::protocol::detail
