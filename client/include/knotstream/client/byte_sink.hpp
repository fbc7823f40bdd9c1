#pragma once
/// \file
/// byte_sink: where a recording_file_writer puts its bytes, the end of a file. The file itself
/// (file_sink: write(2), ftruncate(2), fsync(2)), or in a test a fake that fills up and frees
/// like a disk. The writer keeps what a sink did not take and offers it again (recording_file.hpp).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>

#include "knotstream/core/result.hpp"

namespace knotstream::client {

/// The end of a file that bytes are appended to. Not synchronised; never throws except
/// std::bad_alloc.
class byte_sink {
 public:
  virtual ~byte_sink() = default;

  /// What one write did: the bytes appended (all of them, or fewer with a failure).
  struct write_result {
    std::size_t written = 0;
    std::optional<error> failure;  ///< why not all (a full disk: "No space left on device")
  };
  /// Append `bytes` at the end of the file.
  virtual write_result write(std::span<const std::uint8_t> bytes) = 0;
  /// Cut the file to its first `size` bytes; later writes append after them.
  virtual result<void> truncate(std::uint64_t size) = 0;
  /// Push what was written to the disk (fsync).
  virtual result<void> sync() = 0;
  /// Close the file (after which the sink takes nothing).
  virtual result<void> close() = 0;
};

/// A file on disk as a byte_sink: a descriptor opened for appending, closed by close() or the
/// destructor. Errors name the file and errno's text.
class file_sink final : public byte_sink {
 public:
  /// Create (or empty) `path`.
  static result<std::unique_ptr<file_sink>> create(const std::filesystem::path& path);
  /// Open an existing `path` to append to it.
  static result<std::unique_ptr<file_sink>> append_to(const std::filesystem::path& path);
  /// Take over `fd`, open for appending to `path` (named in errors).
  file_sink(int fd, std::filesystem::path path) : fd_(fd), path_(std::move(path)) {}
  ~file_sink() override;
  file_sink(const file_sink&) = delete;
  file_sink& operator=(const file_sink&) = delete;

  write_result write(std::span<const std::uint8_t> bytes) override;
  result<void> truncate(std::uint64_t size) override;
  result<void> sync() override;
  result<void> close() override;

 private:
  int fd_ = -1;
  std::filesystem::path path_;
};

}  // namespace knotstream::client
