// Parse throughput of the readers on real files (bytes already in memory).
//   build/<dir>/bench/formats/bench_formats [--benchmark_filter=C3d]
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/trc.hpp"

namespace {

std::filesystem::path corpus_dir() {
  if (const char* env = std::getenv("KNOTSTREAM_CORPUS_DIR"); env != nullptr && *env != '\0') return env;
  return KNOTSTREAM_DEFAULT_CORPUS_DIR;
}

std::vector<char> read_file(const std::string& name) {
  std::ifstream in(corpus_dir() / name, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void c3d_parse(benchmark::State& state, const std::string& name) {
  const auto bytes = read_file(name);
  if (bytes.empty()) {
    state.SkipWithError(("corpus file missing: " + name).c_str());
    return;
  }
  const std::span<const std::uint8_t> in(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  for (auto _ : state) {
    auto r = knotstream::formats::read_c3d(in);
    if (!r.ok()) state.SkipWithError(r.err().describe().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(bytes.size()));
}

void trc_parse(benchmark::State& state) {
  const auto bytes = read_file("SprintMotion.trc");
  if (bytes.empty()) {
    state.SkipWithError("corpus file missing: SprintMotion.trc");
    return;
  }
  for (auto _ : state) {
    auto r = knotstream::formats::read_trc({bytes.data(), bytes.size()});
    benchmark::DoNotOptimize(r);
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(bytes.size()));
}

void c3d_write(benchmark::State& state) {
  const auto bytes = read_file("RCH.08.c3d");
  auto r = knotstream::formats::read_c3d(
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
  if (!r.ok()) {
    state.SkipWithError("cannot read RCH.08.c3d");
    return;
  }
  std::size_t out = 0;
  for (auto _ : state) {
    auto w = knotstream::formats::write_c3d(r->points);
    out = w->size();
    benchmark::DoNotOptimize(w);
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(out));
}

}  // namespace

// The largest corpus file (3.2 MB, 311 points, float, 660 analog values per frame skipped).
BENCHMARK_CAPTURE(c3d_parse, RCH08_float, std::string("RCH.08.c3d"))->Unit(benchmark::kMillisecond);
// int16 storage, DEC processor.
BENCHMARK_CAPTURE(c3d_parse, walkingOptiTrack_dec_int16, std::string("walkingOptiTrack.c3d"))->Unit(benchmark::kMillisecond);
// Point data only, no analog: the decode loop itself.
BENCHMARK_CAPTURE(c3d_parse, basket_sprint_float_points_only, std::string("kinematics_basket_sprint.c3d"))->Unit(benchmark::kMillisecond);
BENCHMARK(trc_parse)->Unit(benchmark::kMillisecond);
BENCHMARK(c3d_write)->Unit(benchmark::kMillisecond);
