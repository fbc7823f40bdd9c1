#include "knotstream/test/corpus.hpp"

#include <algorithm>
#include <cstdlib>
#include <string_view>

namespace knotstream::test {

std::filesystem::path corpus_dir() {
  if (const char* env = std::getenv("KNOTSTREAM_CORPUS_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return KNOTSTREAM_DEFAULT_CORPUS_DIR;
}

bool corpus_available() { return std::filesystem::is_directory(corpus_dir()); }

bool running_in_ci() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && (std::string_view(ci) == "true" || std::string_view(ci) == "1");
}

std::vector<std::filesystem::path> corpus_files(const std::string& extension) {
  std::vector<std::filesystem::path> out;
  if (!corpus_available()) return out;
  for (const auto& entry : std::filesystem::directory_iterator(corpus_dir())) {
    if (entry.is_regular_file() && entry.path().extension() == extension) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::filesystem::path bundled_recording() { return KNOTSTREAM_BUNDLED_RECORDING; }

}  // namespace knotstream::test
