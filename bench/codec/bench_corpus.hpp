#pragma once
// The codec benchmarks' corpus: the 22 distinct recordings (every .c3d of
// $KNOTSTREAM_CORPUS_DIR, default the build's KNOTSTREAM_DEFAULT_CORPUS_DIR, with only
// Eb015pr.c3d of the six Eb015 encodings), loaded in name order. Empty when the folder is absent.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/formats/load.hpp"

namespace knotstream::bench {

inline std::vector<trajectory> load_codec_corpus() {
  std::vector<trajectory> out;
  const char* env = std::getenv("KNOTSTREAM_CORPUS_DIR");
  const std::filesystem::path dir = env ? env : KNOTSTREAM_DEFAULT_CORPUS_DIR;
  std::vector<std::filesystem::path> files;
  if (std::filesystem::exists(dir)) {
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      const auto n = e.path().filename().string();
      if (e.path().extension() != ".c3d" || (n.rfind("Eb015", 0) == 0 && n != "Eb015pr.c3d")) continue;
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    if (auto t = formats::load_recording(f)) out.push_back(std::move(*t));
  }
  return out;
}

}  // namespace knotstream::bench
