#pragma once
// Test-only helpers: whole-file reads and the reference folder.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace knotstream::test {

/// The bytes of a file (empty vector and a GoogleTest failure when it cannot be read).
std::vector<std::uint8_t> read_bytes(const std::filesystem::path& path);
/// A corpus file by name.
std::filesystem::path corpus_file(const std::string& name);
/// A name usable as a GoogleTest parameter name (letters and digits only).
std::string test_name(const std::filesystem::path& path);

}  // namespace knotstream::test
