#pragma once
/// \file
/// Recording files on disk (docs/protocol.md §7): a thin layer of file I/O over the pure
/// protocol::recording_reader and protocol::recording_writer.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "knotstream/client/byte_sink.hpp"
#include "knotstream/client/recorder_stop.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::client {

/// What reading a recording file found.
struct recording_summary {
  std::uint64_t records = 0;
  std::uint64_t file_size = 0;
  std::uint64_t complete_size = 0;     ///< offset after the last complete record
  std::uint64_t discarded_bytes = 0;   ///< cut-short tail (or everything after a corruption)
  std::optional<error> corruption;     ///< a bad header, CRC or record; records before it were delivered
  std::vector<protocol::index_entry> sync_points;
  protocol::session_validator state;   ///< session state after the last complete record
  protocol::recording_position position;  ///< what a writer needs to continue the file
  std::uint16_t version = 0;                ///< the file's format version
  /// Bytes of the records of each type, framing included (spec §9.5: the rest of a version 2
  /// file is its header and the blocks' lengths and CRCs).
  std::map<protocol::record_type, std::uint64_t> bytes_by_type;
  /// The file ends with a recorder's stop (client/recorder_stop.hpp): no record but an INDEX
  /// follows it. A file a crash cut short has none.
  std::optional<recorder_stop> stopped;
};

/// Read a recording in chunks, handing each record to `on_record`. Fails only when the file
/// cannot be opened or read; a cut-short or corrupt file is reported in the summary.
result<recording_summary> read_recording_file(const std::filesystem::path& path,
                                              const std::function<void(const protocol::record&)>& on_record);

/// Appends records to a recording file. Not synchronised; errors are results, never throws
/// except std::bad_alloc.
///
/// The file is always a valid recording (docs/protocol.md §7) up to its last whole record or
/// version 2 block: a write that fails (a full disk) is cut back to there, and the bytes not
/// written are held, in order, and offered again by the next flush(), so that a disk that fills
/// and then frees loses nothing and leaves the same file as one that never filled.
class recording_file_writer {
 public:
  recording_file_writer() = default;
  ~recording_file_writer();
  recording_file_writer(const recording_file_writer&) = delete;
  recording_file_writer& operator=(const recording_file_writer&) = delete;

  /// Create (or replace) `path` and write the file header (format version 2 unless `options`
  /// say otherwise).
  result<void> create(const std::filesystem::path& path, const protocol::recording_options& options = {});
  /// The same on `sink`, an empty file (a test's fake disk).
  result<void> create(std::unique_ptr<byte_sink> sink, const protocol::recording_options& options = {});
  /// Open an existing recording to continue it: reads it, cuts off a partial tail, and returns
  /// the session state to resume from (protocol::session_validator; pass it in
  /// client_options::resume_state). A corrupt file is an error.
  /// A file without even a whole header is started afresh with `fresh`.
  result<protocol::session_validator> open_append(const std::filesystem::path& path,
                                                  const protocol::recording_options& fresh = {});
  /// Append one record (validated as a reader would), to memory: flush() writes it.
  result<void> append(const protocol::message& m, std::uint16_t flags = 0);
  /// Write every record appended so far, and push it to the disk when `durable` (fsync). On a
  /// failure the file ends at its last whole record or block and the rest is held for the next
  /// flush (held_bytes()); the failure is returned (it names errno's text).
  result<void> flush(bool durable = false);
  /// Append the INDEX of SYNC points, flush durably and close. Bytes that still cannot be
  /// written are lost (the file stays whole up to written_size()) and the failure returned.
  result<void> close(bool with_index = true);
  /// Bytes of the recording so far (the file's size once every byte is written).
  [[nodiscard]] std::uint64_t size() const { return writer_.size(); }
  /// Bytes in the file: whole records or blocks, a valid recording.
  [[nodiscard]] std::uint64_t written_size() const { return written_; }
  /// Bytes appended but not in the file: held in memory after a failed write, or not flushed yet.
  [[nodiscard]] std::uint64_t held_bytes() const { return buffer_.size() + writer_.pending_bytes(); }

 private:
  void take(std::size_t before);  // bytes the writer appended since `before` end a whole unit

  std::unique_ptr<byte_sink> sink_;
  protocol::recording_writer writer_;
  std::vector<std::uint8_t> buffer_;  ///< bytes not yet in the file, from written_ on
  std::vector<std::size_t> cuts_;     ///< offsets in buffer_ where a whole record or block ends
  std::uint64_t written_ = 0;
  bool tail_dirty_ = false;           ///< the file may end past written_ (a truncate failed)
};

}  // namespace knotstream::client
