// Encode and decode throughput of the stream codec, and encode of the offline file formats, over
// the corpus (22 distinct recordings), in marker-samples per second (frames × markers, the raw
// slots). Run: build/.../bench/codec/codec_bench
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/offline.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "bench_corpus.hpp"

namespace {

using namespace knotstream;

const std::vector<trajectory>& corpus() {
  static const std::vector<trajectory> all = bench::load_codec_corpus();
  return all;
}

std::int64_t slots() {
  std::int64_t n = 0;
  for (const auto& t : corpus()) n += std::int64_t(t.frames * t.marker_count());
  return n;
}

codec::compress_options options(double bound_mm) {
  codec::compress_options o;
  o.config.error_bound_mm = bound_mm;
  o.config.max_latency = std::chrono::milliseconds(100);
  return o;
}

void BM_StreamEncode(benchmark::State& state) {
  const double bound = double(state.range(0)) / 10.0;
  if (corpus().empty()) state.SkipWithError("corpus not found");
  std::size_t bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    for (const auto& t : corpus()) {
      auto s = codec::compress_trajectory(t, options(bound));
      bytes += codec::encoded_bytes(*s);
      benchmark::DoNotOptimize(s);
    }
  }
  state.SetItemsProcessed(state.iterations() * slots());
  state.counters["bytes"] = double(bytes);
}
BENCHMARK(BM_StreamEncode)->Arg(10)->Arg(50)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

void BM_StreamDecode(benchmark::State& state) {
  const double bound = double(state.range(0)) / 10.0;
  std::vector<codec::encoded_stream> streams;
  for (const auto& t : corpus()) streams.push_back(std::move(*codec::compress_trajectory(t, options(bound))));
  if (corpus().empty()) state.SkipWithError("corpus not found");
  for (auto _ : state) {
    for (std::size_t i = 0; i < streams.size(); ++i) {
      auto d = codec::decompress_stream(streams[i], corpus()[i].frames, {});
      benchmark::DoNotOptimize(d);
    }
  }
  state.SetItemsProcessed(state.iterations() * slots());
}
BENCHMARK(BM_StreamDecode)->Arg(10)->Arg(50)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

void BM_OfflineGreedy(benchmark::State& state) {
  const double bound = double(state.range(0)) / 10.0;
  for (auto _ : state)
    for (const auto& t : corpus()) benchmark::DoNotOptimize(codec::resample_offline(t, bound));
  state.SetItemsProcessed(state.iterations() * slots());
}
BENCHMARK(BM_OfflineGreedy)->Arg(10)->Arg(50)->Unit(benchmark::kMillisecond);

// The offline file formats (the greedy or the sync baseline on the grid, proof, range coding),
// whole recordings: arg 0 = bound in mm×10, arg 1 = 1 offline / 2 sync.
void BM_OfflineFormatEncode(benchmark::State& state) {
  codec::compress_options o;
  o.config.error_bound_mm = double(state.range(0)) / 10.0;
  o.mode = codec::compress_mode(state.range(1));
  if (corpus().empty()) state.SkipWithError("corpus not found");
  std::size_t bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    for (const auto& t : corpus()) {
      auto s = codec::compress_trajectory(t, o);
      bytes += codec::encoded_bytes(*s);
      benchmark::DoNotOptimize(s);
    }
  }
  state.SetItemsProcessed(state.iterations() * slots());
  state.counters["bytes"] = double(bytes);
}
BENCHMARK(BM_OfflineFormatEncode)->Args({10, 1})->Args({50, 1})->Args({10, 2})->Args({50, 2})->Unit(benchmark::kMillisecond);

}  // namespace
