#pragma once
/// \file
/// The recording file format (spec §7) over byte buffers: a pure writer that produces the bytes
/// to append, and readers that accept a file cut short at any byte.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/step_state.hpp"

namespace knotstream::protocol {

/// Recording file header size in bytes.
inline constexpr std::size_t k_file_header_size = 16;
/// The recording format version writers write by default (spec §9.5); readers read 1 and 2.
inline constexpr std::uint16_t k_recording_version = 2;
/// The highest recording format version this library reads.
inline constexpr std::uint16_t k_max_recording_version = 2;
/// Largest version 2 block (its records, without the length and CRC) a reader accepts: one
/// record of the largest body, or the writer's block size.
inline constexpr std::uint64_t k_max_block_length = k_max_body_length + 64;

/// Append the 16-byte file header ("KNSTREC\0", version, flags, CRC) to `out`.
void encode_file_header(std::vector<std::uint8_t>& out, std::uint16_t version = k_recording_version);
/// Check a complete 16-byte file header; returns the file's format version (1 or 2).
result<std::uint16_t> check_file_header(std::span<const std::uint8_t> bytes);
/// True when the record type may appear in a recording file (spec §7).
bool allowed_in_file(std::uint16_t type) noexcept;

/// How a recording is written.
struct recording_options {
  /// Format version: 2 (blocks of compact records, spec §9.5) or 1 (spec §7).
  std::uint16_t version = k_recording_version;
  /// Version 2: a SYNC keeps its state (a seek point) when this much capture time (at the
  /// DESCRIPTOR's rate) has passed since the last one that did; the others are written bare, as
  /// a reader of the file has every record before them. Also kept: the first SYNC after a SKIP.
  double seek_interval_s = 10.0;
  /// Version 2: a block is closed before it would grow beyond this many bytes (a larger single
  /// record is a block of its own), and before every SYNC that keeps its state. A file cut
  /// short keeps every whole block: 4 KiB loses little of a damaged file and costs 6 bytes in
  /// 4 096 (0.15 %).
  std::size_t block_bytes = 4u << 10;
};

/// The writer's view of a version 2 file so far: what it needs to continue the file.
struct recording_position {
  std::uint16_t version = k_recording_version;
  session_validator validator;                ///< session rules after the last complete record
  compact_state compact;                      ///< version 2: what the next record may leave out
  std::optional<std::uint64_t> last_seek_frame;  ///< version 2: frame of the last SYNC with a state
  step_state step;                            ///< version 2: whether a reader from the start is in step
  double rate_hz = 0;                         ///< the current DESCRIPTOR's rate
  std::vector<index_entry> sync_points;       ///< SYNCs with a state, and their file offsets
  std::uint64_t size = 0;                     ///< bytes of the file's complete part

  /// Account for a record written or read (the version 2 bookkeeping; validator excluded).
  void account(const message& m);
};

/// Produces the bytes of a recording, record by record, for the caller to append to a file.
///
/// Validates each record as a reader will (spec §6-7) so it never writes a file it cannot
/// read back, and remembers the offset of every SYNC for the optional closing INDEX. Version 2
/// gathers records into a block and hands it to the caller when the block is closed (by size, at
/// a seek point, or by flush()). Not synchronised; never throws except std::bad_alloc.
class recording_writer {
 public:
  explicit recording_writer(recording_options options = {});
  /// Append the file header to `out`; call once, first.
  void begin(std::vector<std::uint8_t>& out);
  /// Append one record (to `out`, or to the open block). On error nothing is appended and the
  /// state is unchanged.
  result<void> append(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags = 0);
  /// Version 2: close the open block, appending it to `out` (call before the bytes must be on
  /// disk). Version 1: nothing to do.
  void flush(std::vector<std::uint8_t>& out);
  /// Continue a file whose complete part a reader found (recording_reader::position()), instead
  /// of begin(). The file's own version is kept.
  void resume(const recording_position& position);
  /// Append the INDEX of SYNC points (optional; call last).
  result<void> finish(std::vector<std::uint8_t>& out);
  /// Bytes handed to the caller so far (the file size if every byte was written).
  [[nodiscard]] std::uint64_t size() const { return pos_.size; }
  /// Bytes of records in the open block (and a KNOTS waiting for its GAPs), not yet handed over.
  [[nodiscard]] std::size_t pending_bytes() const { return block_.size() + (held_ ? held_->k.payload.size() + 1 : 0); }
  [[nodiscard]] const std::vector<index_entry>& sync_points() const { return pos_.sync_points; }
  [[nodiscard]] std::uint16_t version() const { return pos_.version; }

 private:
  result<void> append_v1(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags);
  result<void> append_v2(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags);

  void write_held(std::vector<std::uint8_t>& out);
  void close_block(std::vector<std::uint8_t>& out);
  void put_record(std::uint16_t type, std::uint16_t flags, std::vector<std::uint8_t>& out);

  /// Version 2: a KNOTS record waits for the GAPs that follow it, to carry them (§9.4).
  struct held_knots {
    knots k;
    std::uint16_t flags = 0;
    compact_state before;  ///< the state the KNOTS is encoded in
    std::vector<gap> gaps;
  };

  recording_options options_;
  recording_position pos_;
  std::optional<held_knots> held_;
  std::vector<std::uint8_t> block_;  ///< version 2: records of the open block
  std::vector<std::uint8_t> scratch_;
  bool begun_ = false;
};

/// Incremental recording reader: feed the file in chunks of any size, then call finish().
///
/// A file cut short is not an error: the bytes after the last complete record are reported as
/// discarded. A bad header, bad CRC or invalid record is an error; the records before it stay
/// valid. Not synchronised; never throws except std::bad_alloc.
class recording_reader {
 public:
  explicit recording_reader(std::uint32_t max_body_length = k_max_body_length);

  /// Consume a chunk; complete records are appended to `out` and, when `sizes` is given, the
  /// bytes each took in the file (its framing included; a version 2 block's own length and CRC
  /// are not any record's) to `*sizes`. Returns the decoder's result.
  feed_result feed(std::span<const std::uint8_t> bytes, std::vector<record>& out,
                   std::vector<std::uint64_t>* sizes = nullptr);

  /// At end of file, after the last feed(): tells a cut from damage where only the whole file
  /// can (spec §9.5). A version 2 block whose length runs past the end of the file is a cut,
  /// unless a complete block (its CRC valid) ends the file after it: then its length is damaged,
  /// and failure() says so. Returns failure(). Feeding more afterwards is not allowed.
  const std::optional<error>& finish();
  /// At end of file: bytes not part of any complete record (partial header or record, or
  /// everything after an error).
  [[nodiscard]] std::uint64_t discarded_bytes() const;
  /// File offset after the last complete record.
  [[nodiscard]] std::uint64_t complete_offset() const;
  /// True when the file header has been read and accepted.
  [[nodiscard]] bool header_ok() const { return header_done_; }
  [[nodiscard]] const std::optional<error>& failure() const { return failure_; }
  /// Session state after the last complete record (to continue the file or the session).
  [[nodiscard]] const session_validator& state() const;
  /// SYNC points seen so far (offset of each SYNC record, or of the version 2 block that starts
  /// with it), for seeking.
  [[nodiscard]] const std::vector<index_entry>& sync_points() const { return sync_points_; }
  /// The file's format version (0 before the header is read).
  [[nodiscard]] std::uint16_t version() const { return version_; }
  /// What a writer needs to continue the file after its complete part.
  [[nodiscard]] recording_position position() const;

 private:
  feed_result feed_v2(std::span<const std::uint8_t> bytes, std::vector<record>& out);
  std::size_t decode_block(std::span<const std::uint8_t> data, std::vector<record>& out, feed_result& res);
  std::vector<std::uint64_t>* sizes_ = nullptr;  ///< during feed() only
  void fail_v2(std::string message, std::uint64_t offset);

  std::vector<std::uint8_t> header_;
  bool header_done_ = false;
  std::uint16_t version_ = 0;
  std::uint32_t max_body_length_;
  record_decoder decoder_;  ///< version 1
  std::uint64_t total_ = 0;
  std::optional<error> failure_;
  std::vector<index_entry> sync_points_;
  // Version 2: the block being received, and what the records so far imply.
  std::vector<std::uint8_t> pending_;
  std::uint64_t complete_v2_ = 0;  ///< file offset after the last complete block
  recording_position v2_;
};

/// Everything read from a recording held in memory.
struct recording_contents {
  std::vector<record> records;
  std::uint64_t discarded_bytes = 0;   ///< bytes after the last complete record
  std::optional<error> failure;        ///< a corrupt record or header (records before it are kept)
  std::vector<index_entry> sync_points;
};

/// Read a whole recording from memory (spec §7), finish() included. Never fails for a file cut
/// short.
recording_contents read_recording(std::span<const std::uint8_t> file);

}  // namespace knotstream::protocol
