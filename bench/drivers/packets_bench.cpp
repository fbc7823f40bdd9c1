// Packet decoding throughput at 200 markers: frames/s through frame_decoder, fed in chunks the
// size of a serial read (64 B) and of a USB bulk transfer (16 KiB), per encoding.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include "knotstream/formats/load.hpp"
#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/frame_decoder.hpp"

namespace kp = knotstream::packets;

namespace {

constexpr std::size_t k_markers = 200;

/// 1000 frames of 200 markers: the bundled recording's 18 markers tiled, shifted 1 m per copy.
std::vector<std::uint8_t> make_stream(kp::encoding e, std::size_t& frames) {
  auto rec = knotstream::formats::load_recording(KNOTSTREAM_BUNDLED_RECORDING);
  if (!rec) {
    std::fprintf(stderr, "%s\n", rec.err().describe().c_str());
    std::abort();
  }
  std::vector<std::uint8_t> bytes;
  frames = 1000;
  knotstream::frame f;
  f.positions_mm.resize(k_markers);
  f.status.resize(k_markers);
  for (std::size_t i = 0; i < frames; ++i) {
    const std::size_t src = i % rec->frames;
    f.counter = i;
    f.device_time_us = i * 1000;
    for (std::size_t m = 0; m < k_markers; ++m) {
      const std::size_t sm = m % rec->marker_count();
      f.positions_mm[m] = rec->at(src, sm) + knotstream::vec3{1000.0 * double(m / rec->marker_count()), 0, 0};
      f.status[m] = rec->is_valid(src, sm) ? knotstream::marker_status::visible : knotstream::marker_status::occluded;
    }
    kp::append_frame(bytes, f, e);
  }
  return bytes;
}

struct counting_handler final : kp::stream_handler {
  std::size_t frames = 0;
  double checksum = 0;
  void on_frame(knotstream::frame& f) override {
    ++frames;
    checksum += f.positions_mm[0].y;
  }
  void on_dropped(const kp::dropped_range&) override {}
  void on_reply(const kp::packet&) override {}
};

void decode(benchmark::State& state, kp::encoding e) {
  std::size_t frames = 0;
  const auto bytes = make_stream(e, frames);
  const auto chunk = static_cast<std::size_t>(state.range(0));
  for (auto _ : state) {
    kp::frame_decoder d;
    counting_handler h;
    for (std::size_t pos = 0; pos < bytes.size(); pos += chunk)
      d.feed(std::span(bytes).subspan(pos, std::min(chunk, bytes.size() - pos)), h);
    if (h.frames != frames) state.SkipWithError("lost frames");
    benchmark::DoNotOptimize(h.checksum);
  }
  state.counters["frames/s"] = benchmark::Counter(double(frames) * double(state.iterations()), benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes.size()) * static_cast<std::int64_t>(state.iterations()));
}

void BM_decode_200_markers_int32(benchmark::State& s) { decode(s, kp::encoding::int32_centi_mm); }
void BM_decode_200_markers_int24(benchmark::State& s) { decode(s, kp::encoding::int24_centi_mm); }
void BM_decode_200_markers_float32(benchmark::State& s) { decode(s, kp::encoding::float32_mm); }

}  // namespace

BENCHMARK(BM_decode_200_markers_int32)->Arg(64)->Arg(16384);
BENCHMARK(BM_decode_200_markers_int24)->Arg(64)->Arg(16384);
BENCHMARK(BM_decode_200_markers_float32)->Arg(16384);
