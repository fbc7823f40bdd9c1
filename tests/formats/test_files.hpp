#pragma once
// Test-only helpers of the format tests: corpus files by name, test names from paths. (Whole-file
// reads, read_bytes, are tests/support's.)

#include <filesystem>
#include <string>
#include <vector>

#include "knotstream/test/corpus.hpp"
#include "knotstream/test/files.hpp"

namespace knotstream::test {

/// A corpus file by name.
std::filesystem::path corpus_file(const std::string& name);
/// A name usable as a GoogleTest parameter name (letters and digits only).
std::string test_name(const std::filesystem::path& path);

/// The c3d.org sample suite: $KNOTSTREAM_C3D_ORG_DIR, else the corpus folder's sibling c3d-org
/// (../shared/data/c3d-org).
std::filesystem::path c3d_org_dir();
/// Every .c3d/.C3D file of the suite, sorted by name (empty when the folder is absent).
std::vector<std::filesystem::path> c3d_org_files();

}  // namespace knotstream::test

/// As KNOTSTREAM_REQUIRE_CORPUS, for the c3d.org suite: skip when absent, fail under CI.
#define KNOTSTREAM_REQUIRE_C3D_ORG()                                                        \
  do {                                                                                      \
    if (!std::filesystem::is_directory(::knotstream::test::c3d_org_dir())) {                \
      if (::knotstream::test::running_in_ci()) {                                            \
        FAIL() << "c3d.org suite not found at " << ::knotstream::test::c3d_org_dir();       \
      }                                                                                     \
      GTEST_SKIP() << "c3d.org suite not found at " << ::knotstream::test::c3d_org_dir()    \
                   << "; set KNOTSTREAM_C3D_ORG_DIR to run it";                             \
    }                                                                                       \
  } while (0)
