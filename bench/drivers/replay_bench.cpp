// Replay of a knotstream recording: how fast replay_file decodes a .ksr into the frames it plays
// (frames/s, samples/s), for the bundled recording (18 markers, 240 Hz) tiled to 200 markers.
// The file is made once by the session pipeline, as `knotstream compress` does.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/compress_to_recording.hpp"

namespace {

knotstream::trajectory tiled(const knotstream::trajectory& in, std::size_t markers) {
  knotstream::trajectory out;
  out.rate_hz = in.rate_hz;
  for (std::size_t k = 0; k < markers; ++k) out.labels.push_back(in.labels[k % in.marker_count()] + std::to_string(k));
  out.resize(in.frames);
  for (std::size_t f = 0; f < in.frames; ++f)
    for (std::size_t k = 0; k < markers; ++k) {
      const std::size_t m = k % in.marker_count();
      out.positions_mm[out.index(f, k)] = in.at(f, m) + knotstream::vec3{1000.0 * double(k / in.marker_count()), 0, 0};
      out.valid[out.index(f, k)] = in.valid[in.index(f, m)];
    }
  return out;
}

std::vector<std::uint8_t> make_recording(const knotstream::trajectory& t) {
  knotstream::session::pipeline_config pc;
  pc.error_bound_mm = 5.0;
  knotstream::session::source_identity id;
  id.labels = t.labels;
  id.rate_hz = t.rate_hz;
  auto rec = knotstream::session::compress_to_recording(t, pc, id);
  if (!rec) std::abort();
  return std::move(rec->bytes);
}

void BM_decode_ksr(benchmark::State& state) {
  auto rec = knotstream::formats::load_recording(KNOTSTREAM_BUNDLED_RECORDING);
  if (!rec) {
    std::fprintf(stderr, "%s\n", rec.err().describe().c_str());
    std::abort();
  }
  const auto t = tiled(*rec, static_cast<std::size_t>(state.range(0)));
  const auto file = make_recording(t);
  for (auto _ : state) {
    auto d = knotstream::drivers::decode_knotstream_recording(file);
    if (!d || d->frames != t.frames) state.SkipWithError("decode failed");
    benchmark::DoNotOptimize(d->positions_mm.data());
  }
  const double frames = double(t.frames) * double(state.iterations());
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["samples/s"] = benchmark::Counter(frames * double(t.marker_count()), benchmark::Counter::kIsRate);
  state.counters["file_bytes"] = double(file.size());
  state.SetBytesProcessed(static_cast<std::int64_t>(file.size()) * static_cast<std::int64_t>(state.iterations()));
}

}  // namespace

BENCHMARK(BM_decode_ksr)->Arg(18)->Arg(200)->Unit(benchmark::kMillisecond);
