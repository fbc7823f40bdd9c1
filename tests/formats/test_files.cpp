#include "test_files.hpp"

#include <algorithm>
#include <cstdlib>

#include "knotstream/test/corpus.hpp"

namespace knotstream::test {

std::filesystem::path corpus_file(const std::string& name) { return corpus_dir() / name; }

std::string test_name(const std::filesystem::path& path) {
  std::string out;
  for (char c : path.filename().string()) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) out += c;
  }
  return out;
}

std::filesystem::path c3d_org_dir() {
  if (const char* env = std::getenv("KNOTSTREAM_C3D_ORG_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return (corpus_dir() / "..").lexically_normal() / "c3d-org";
}

std::vector<std::filesystem::path> c3d_org_files() {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  if (!std::filesystem::is_directory(c3d_org_dir(), ec)) return out;
  for (const auto& entry : std::filesystem::directory_iterator(c3d_org_dir())) {
    const auto ext = entry.path().extension().string();
    if (entry.is_regular_file() && (ext == ".c3d" || ext == ".C3D")) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace knotstream::test
