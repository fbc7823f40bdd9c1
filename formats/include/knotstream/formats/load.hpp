#pragma once
/// \file
/// Reading and writing recordings by file name: the thin file-I/O helper around the pure
/// byte-buffer readers and writers (c3d.hpp, trc.hpp, csv.hpp).

#include <cstdint>
#include <filesystem>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::formats {

/// Read a whole file into memory. Errors name the file (missing, unreadable, short read).
result<std::vector<std::uint8_t>> read_file(const std::filesystem::path& path);

/// Read a C3D (.c3d), TRC (.trc) or CSV (.csv, the layout write_csv writes) file, chosen by
/// extension (case-insensitive).
/// Errors name the file and what is wrong; never throws.
result<trajectory> load_recording(const std::filesystem::path& path);

/// Write a trajectory as C3D, TRC or CSV, chosen by extension (.c3d, .trc, .csv).
result<void> save_recording(const trajectory& t, const std::filesystem::path& path);

}  // namespace knotstream::formats
