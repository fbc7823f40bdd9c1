#pragma once
/// \file
/// Reading a knotstream recording file back into a trajectory, for the tools that need samples.

#include <cstdint>
#include <filesystem>

#include "knotstream/core/trajectory.hpp"

namespace knotstream::tools {

/// A decoded recording and what reading it found.
struct decoded_recording {
  knotstream::trajectory trajectory;
  std::uint64_t records = 0;
  std::uint64_t discarded_bytes = 0;  ///< a cut-short tail
  std::uint64_t skipped_records = 0;  ///< SKIPs in the file
  std::uint64_t dropped_frames = 0;   ///< DROPs in the file
  double error_bound_mm = 0;          ///< the bound the DESCRIPTOR states
};

/// Decode every frame of a recording. Throws command_error on an unreadable or corrupt file.
decoded_recording read_recording_as_trajectory(const std::filesystem::path& path);

}  // namespace knotstream::tools
