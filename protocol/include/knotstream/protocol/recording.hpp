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
#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/stream_decoder.hpp"

namespace knotstream::protocol {

/// Recording file header size in bytes.
inline constexpr std::size_t k_file_header_size = 16;

/// Append the 16-byte file header ("KNSTREC\0", version, flags, CRC) to `out`.
void encode_file_header(std::vector<std::uint8_t>& out);
/// Check a complete 16-byte file header.
result<void> check_file_header(std::span<const std::uint8_t> bytes);
/// True when the record type may appear in a recording file (spec §7).
bool allowed_in_file(std::uint16_t type) noexcept;

/// Produces the bytes of a recording, record by record, for the caller to append to a file.
///
/// Validates each record as a reader will (spec §6-7) so it never writes a file it cannot
/// read back, and remembers the offset of every SYNC for the optional closing INDEX. Not
/// synchronised; never throws except std::bad_alloc.
class recording_writer {
 public:
  /// Append the file header to `out`; call once, first.
  void begin(std::vector<std::uint8_t>& out);
  /// Append one record to `out`. On error nothing is appended and the state is unchanged.
  result<void> append(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags = 0);
  /// Continue a file already written up to `size` bytes (header included), whose records left
  /// the session in `state` (recording_reader::state()), instead of begin().
  void resume(const session_validator& state, std::vector<index_entry> sync_points, std::uint64_t size);
  /// Append the INDEX of SYNC points (optional; call last).
  result<void> finish(std::vector<std::uint8_t>& out);
  /// Bytes produced so far (the file size if every byte was written).
  [[nodiscard]] std::uint64_t size() const { return size_; }
  [[nodiscard]] const std::vector<index_entry>& sync_points() const { return sync_points_; }

 private:
  session_validator validator_;
  std::vector<index_entry> sync_points_;
  std::uint64_t size_ = 0;
  bool begun_ = false;
};

/// Incremental recording reader: feed the file in chunks of any size, then call finish().
///
/// A file cut short is not an error: finish() reports the bytes after the last complete record
/// as discarded. A bad header, bad CRC or invalid record is an error; the records before it
/// stay valid. Not synchronised; never throws except std::bad_alloc.
class recording_reader {
 public:
  explicit recording_reader(std::uint32_t max_body_length = k_max_body_length);

  /// Consume a chunk; complete records are appended to `out`. Returns the decoder's result.
  feed_result feed(std::span<const std::uint8_t> bytes, std::vector<record>& out);

  /// At end of file: bytes not part of any complete record (partial header or record, or
  /// everything after an error).
  [[nodiscard]] std::uint64_t discarded_bytes() const;
  /// File offset after the last complete record.
  [[nodiscard]] std::uint64_t complete_offset() const;
  /// True when the file header has been read and accepted.
  [[nodiscard]] bool header_ok() const { return header_done_; }
  [[nodiscard]] const std::optional<error>& failure() const { return failure_; }
  /// Session state after the last complete record (to continue the file or the session).
  [[nodiscard]] const session_validator& state() const { return decoder_.validator(); }
  /// SYNC points seen so far (offset of each SYNC record), for seeking.
  [[nodiscard]] const std::vector<index_entry>& sync_points() const { return sync_points_; }

 private:
  std::vector<std::uint8_t> header_;
  bool header_done_ = false;
  stream_decoder decoder_;
  std::uint64_t total_ = 0;
  std::optional<error> failure_;
  std::vector<index_entry> sync_points_;
};

/// Everything read from a recording held in memory.
struct recording_contents {
  std::vector<record> records;
  std::uint64_t discarded_bytes = 0;   ///< bytes after the last complete record
  std::optional<error> failure;        ///< a corrupt record or header (records before it are kept)
  std::vector<index_entry> sync_points;
};

/// Read a whole recording from memory (spec §7). Never fails for a file cut short.
recording_contents read_recording(std::span<const std::uint8_t> file);

}  // namespace knotstream::protocol
