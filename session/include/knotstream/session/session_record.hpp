#pragma once
/// \file
/// session_record: one encoded session record as the pipeline makes it and every consumer (the
/// daemon's retention log and spool, `knotstream compress`) stores or sends it unchanged.

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "knotstream/protocol/records.hpp"

namespace knotstream::session {

/// What a record means to delivery (consumers do not parse records). Values never renumbered.
enum class record_kind : std::uint8_t {
  data = 0,        ///< KNOTS, GAP, DROP, TIME, DEVICE_EVENT, END
  sync = 1,        ///< SYNC: a client may start decoding here
  descriptor = 2,  ///< DESCRIPTOR: needed by every decoder of its epoch
};

/// Encoded bytes of one record, shared by everything that holds it (immutable).
using shared_bytes = std::shared_ptr<const std::vector<std::uint8_t>>;

/// One session record as it goes on the wire. Plain value type.
struct logged_record {
  std::uint64_t seq = 0;
  record_kind kind = record_kind::data;
  std::chrono::steady_clock::time_point logged_at{};  ///< set by whoever logs it (the retention log)
  std::uint64_t stream_offset = 0;  ///< bytes of all records before this one (set by the retention log)
  /// The record in protocol version 1 (the spool holds these); null when not made
  /// (session::record_forms::version1).
  shared_bytes bytes;
  /// The record in protocol version 2 (docs/protocol.md §9.7), decodable by any client in step
  /// with the session; null when not made (a consumer re-encodes `bytes` then).
  shared_bytes compact = nullptr;
  /// A SYNC in version 2 without its state (a bare SYNC, §9.3), for a client in step.
  shared_bytes compact_bare = nullptr;
  /// The record itself, for a consumer that frames it its own way (a recording writer); null
  /// when not made (session::record_forms::message).
  std::shared_ptr<const protocol::message> message = nullptr;
  /// A SYNC that keeps its state for every client (a seek point of the recordings made from
  /// the stream, spec §9.5), not only for one that is not in step.
  bool seek_point = false;

  [[nodiscard]] std::uint64_t size() const noexcept { return bytes ? bytes->size() : 0; }
};

}  // namespace knotstream::session
