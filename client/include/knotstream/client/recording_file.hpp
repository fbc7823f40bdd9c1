#pragma once
/// \file
/// Recording files on disk (docs/protocol.md §7): a thin layer of file I/O over the pure
/// protocol::recording_reader and protocol::recording_writer.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <vector>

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
class recording_file_writer {
 public:
  recording_file_writer() = default;
  ~recording_file_writer();
  recording_file_writer(const recording_file_writer&) = delete;
  recording_file_writer& operator=(const recording_file_writer&) = delete;

  /// Create (or replace) `path` and write the file header (format version 2 unless `options`
  /// say otherwise).
  result<void> create(const std::filesystem::path& path, const protocol::recording_options& options = {});
  /// Open an existing recording to continue it: reads it, cuts off a partial tail, and returns
  /// the session state to resume from (protocol::session_validator; pass it in
  /// client_options::resume_state). A corrupt file is an error.
  /// A file without even a whole header is started afresh with `fresh`.
  result<protocol::session_validator> open_append(const std::filesystem::path& path,
                                                  const protocol::recording_options& fresh = {});
  /// Append one record (validated as a reader would).
  result<void> append(const protocol::message& m, std::uint16_t flags = 0);
  /// Push written bytes to the operating system (fflush), and to the disk when `durable` (fsync).
  result<void> flush(bool durable = false);
  /// Append the INDEX of SYNC points and close.
  result<void> close(bool with_index = true);
  [[nodiscard]] std::uint64_t size() const { return writer_.size(); }

 private:
  std::FILE* file_ = nullptr;
  protocol::recording_writer writer_;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace knotstream::client
