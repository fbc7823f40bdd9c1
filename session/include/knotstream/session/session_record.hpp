#pragma once
/// \file
/// session_record: one encoded session record as the pipeline makes it and every consumer (the
/// daemon's retention log and spool, `knotstream compress`) stores or sends it unchanged.

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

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
  shared_bytes bytes;

  [[nodiscard]] std::uint64_t size() const noexcept { return bytes ? bytes->size() : 0; }
};

}  // namespace knotstream::session
