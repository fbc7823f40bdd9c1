#pragma once
// Test-only helpers of the format tests: corpus files by name, test names from paths. (Whole-file
// reads, read_bytes, are tests/support's.)

#include <filesystem>
#include <string>

#include "knotstream/test/files.hpp"

namespace knotstream::test {

/// A corpus file by name.
std::filesystem::path corpus_file(const std::string& name);
/// A name usable as a GoogleTest parameter name (letters and digits only).
std::string test_name(const std::filesystem::path& path);

}  // namespace knotstream::test
