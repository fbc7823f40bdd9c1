#pragma once
/// \file
/// Version 2 ("compact") record bodies (docs/protocol.md §9): the same records as version 1,
/// with variable-length integers and the fields a reader already knows left out (the sequence
/// number of most session records, the epoch, a KNOTS batch's first frame, an elidable SYNC's
/// state). Pure: encoders append to caller buffers, the parser takes bytes.
///
/// What is left out is recovered from a compact_state that writer and reader keep alike, record
/// by record: both call account() with every record, in order.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/session_validator.hpp"

namespace knotstream::protocol {

/// What a reader of version 2 records knows from the records before: the next sequence number,
/// the current epoch and the next KNOTS batch's first frame. Plain value type.
struct compact_state {
  std::optional<std::uint64_t> next_seq;  ///< seq of the next session record, once known
  std::optional<std::uint32_t> epoch;     ///< the current descriptor epoch
  std::optional<std::uint64_t> position;  ///< frame_begin of the next KNOTS, once known
  std::optional<session_id> session;      ///< the current session

  /// Account for a record (decoded, every field known) that was written or read.
  void account(const message& m);
};

/// The compact state implied by a session validator (a reader continuing a session, e.g. after a
/// RESUME): the next seq, epoch and session; the position is not known.
compact_state compact_state_of(const session_validator& v);

/// How a compact body may be shortened beyond what every version 2 body leaves out.
struct compact_options {
  /// A KNOTS batch that starts at compact_state::position omits its first frame. A recording
  /// file does this; the wire does not (a client that skipped records must still place a batch).
  bool implicit_frame_begin = false;
  /// Write a SYNC as a bare sync point (no state, no frame): for a reader that has every record
  /// since the last full SYNC or DESCRIPTOR. The SYNC's frame must be compact_state::position.
  bool elide_sync_state = false;
};

/// Append the version 2 body of `m` to `out`, given the state before it. Validates what the
/// version 1 encoder validates. Errors (nothing appended): a field the state cannot supply
/// (e.g. an elided SYNC whose frame is not the position) or a field out of range.
result<void> encode_compact_body(const message& m, const compact_state& state, const compact_options& options,
                                 std::vector<std::uint8_t>& out);

/// Append the version 2 body of a KNOTS record that carries the GAP records that follow it
/// (§9.4: their seqs are the KNOTS seq + 1, + 2, ..., their epoch the KNOTS epoch).
result<void> encode_compact_knots(const knots& k, std::span<const gap> gaps, const compact_state& state,
                                  const compact_options& options, std::vector<std::uint8_t>& out);

/// Parse the version 2 body of a record of type `type` in `state`. An unknown type gives an
/// unknown_record. A SYNC written bare comes back with an empty `state` and the position as its
/// frame. A KNOTS body that carries GAPs gives them in `*gaps` (in order; an error when `gaps` is
/// null). Errors carry the offset within the body. Allocates only after checking each length
/// against the body.
result<message> parse_compact_body(std::uint16_t type, std::span<const std::uint8_t> body, const compact_state& state,
                                   std::vector<gap>* gaps = nullptr);

/// Most GAP records one KNOTS record carries.
inline constexpr std::size_t k_max_carried_gaps = 65535;

/// Append one whole version 2 wire record (§9.7: type_flags, varint length, body, CRC-32C) for
/// `m`, encoded so that any reader in step with the session decodes it, whatever it received
/// before: the seq and epoch it leaves out are the record's own, a KNOTS names its first frame.
/// `bare_sync`: a SYNC goes without its state (for a reader in step only). The k_flag_resent
/// bit of `flags` is kept; other flag bits are not representable in version 2.
result<void> encode_compact_record(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags = 0,
                                   bool bare_sync = false);

/// Largest version 2 type number: the type shares its byte with the `resent` flag (bit 7).
inline constexpr std::uint16_t k_max_compact_type = 0x7F;
/// Version 2 record flag byte: bit 7 of the type byte is the version 1 `resent` flag.
inline constexpr std::uint8_t k_compact_resent_bit = 0x80;

}  // namespace knotstream::protocol
