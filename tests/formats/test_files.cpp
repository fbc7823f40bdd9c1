#include "test_files.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "knotstream/test/corpus.hpp"

namespace knotstream::test {

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::filesystem::path corpus_file(const std::string& name) { return corpus_dir() / name; }

std::string test_name(const std::filesystem::path& path) {
  std::string out;
  for (char c : path.filename().string()) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) out += c;
  }
  return out;
}

}  // namespace knotstream::test
