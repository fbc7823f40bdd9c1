#include "test_files.hpp"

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

}  // namespace knotstream::test
