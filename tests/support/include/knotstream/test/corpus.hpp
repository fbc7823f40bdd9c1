#pragma once
/// \file
/// Where the real recordings are, for tests and benchmarks.
///
/// The corpus lives outside the repository (../shared/data/mocap). A test that needs it calls
/// KNOTSTREAM_REQUIRE_CORPUS(): it skips with a clear message when the folder is absent, except
/// under CI (environment CI=true), where a missing corpus is a failure.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace knotstream::test {

/// The corpus folder: $KNOTSTREAM_CORPUS_DIR, else the path configured at build time.
std::filesystem::path corpus_dir();
/// True when the corpus folder exists.
bool corpus_available();
/// True when running under CI (CI=true), where skipping corpus tests is not allowed.
bool running_in_ci();
/// Every file in the corpus with the given extension (".c3d", ".trc"), sorted by name.
std::vector<std::filesystem::path> corpus_files(const std::string& extension);
/// The project's bundled demo recording (sim/data/...).
std::filesystem::path bundled_recording();

}  // namespace knotstream::test

#define KNOTSTREAM_REQUIRE_CORPUS()                                                        \
  do {                                                                                     \
    if (!::knotstream::test::corpus_available()) {                                         \
      if (::knotstream::test::running_in_ci()) {                                           \
        FAIL() << "corpus not found at " << ::knotstream::test::corpus_dir()               \
               << " (CI must have ../shared/data/mocap)";                                  \
      }                                                                                    \
      GTEST_SKIP() << "corpus not found at " << ::knotstream::test::corpus_dir()           \
                   << "; set KNOTSTREAM_CORPUS_DIR to run the real-data tests";            \
    }                                                                                      \
  } while (0)
