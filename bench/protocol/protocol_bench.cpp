// Encode and decode throughput of a realistic knot stream: records/s (items_per_second) and
// bytes/s (bytes_per_second, reported as MB/s).
//
// The stream: 40 channels (a full-body marker set), batches completing 0-12 frames, knot
// payloads of 6-40 bytes per channel per batch (the size range of cubic-spline knot batches),
// with SYNC points, GAPs, DROPs, SKIPs and descriptor changes mixed in (session_builder.hpp).
#include <benchmark/benchmark.h>

#include <vector>

#include "../../tests/protocol/session_builder.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace {

using namespace knotstream::protocol;

const std::vector<message>& session() {
  static const auto s = test::make_session(42, 20000, 40);
  return s;
}

const std::vector<std::uint8_t>& stream() {
  static const auto bytes = [] {
    std::vector<std::uint8_t> out;
    encode_preamble(out);
    for (const auto& m : session()) (void)encode(m, out);
    return out;
  }();
  return bytes;
}

void BM_encode_stream(benchmark::State& state) {
  std::vector<std::uint8_t> out;
  out.reserve(stream().size());
  for (auto _ : state) {
    out.clear();
    encode_preamble(out);
    for (const auto& m : session()) (void)encode(m, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * session().size()));
  state.SetBytesProcessed(std::int64_t(state.iterations() * stream().size()));
}
BENCHMARK(BM_encode_stream)->Unit(benchmark::kMillisecond);

// chunk: bytes per feed() call (1448 ~ one TCP segment, 65536 ~ one large socket read).
void BM_decode_stream(benchmark::State& state) {
  const auto chunk = std::size_t(state.range(0));
  const auto& bytes = stream();
  std::vector<record> out;
  out.reserve(session().size());
  for (auto _ : state) {
    out.clear();
    record_decoder d;
    for (std::size_t at = 0; at < bytes.size(); at += chunk)
      (void)d.feed(std::span(bytes).subspan(at, std::min(chunk, bytes.size() - at)), out);
    if (out.size() != session().size()) state.SkipWithError("decode failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * session().size()));
  state.SetBytesProcessed(std::int64_t(state.iterations() * bytes.size()));
}
BENCHMARK(BM_decode_stream)->Arg(1448)->Arg(65536)->Unit(benchmark::kMillisecond);

void BM_crc32c(benchmark::State& state) {
  std::vector<std::uint8_t> data(std::size_t(state.range(0)), 0x5A);
  for (auto _ : state) benchmark::DoNotOptimize(crc32c(data));
  state.SetBytesProcessed(std::int64_t(state.iterations() * data.size()));
}
BENCHMARK(BM_crc32c)->Arg(64)->Arg(4096);

}  // namespace
