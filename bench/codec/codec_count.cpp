// A driver for load-independent measurements of the stream codec over the corpus (22 distinct
// recordings, 100 ms latency), not a Google Benchmark:
//   codec_count hash           FNV-1a of every stream (4 bounds x 20/100/500 ms), aggregate byte
//                              ratios, and a decode check of every stream against the bound
//   codec_count encode <mm>    one compress_trajectory of every recording (function encode_all)
//   codec_count decode <mm>    the same, then one decompress_stream of every stream (decode_all)
// Instruction counts: valgrind --tool=callgrind --toggle-collect='encode_all*' codec_count encode 1
// (or 'decode_all*' ... decode 1); docs/resampling.md, "Throughput".
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "knotstream/codec/compress.hpp"
#include "bench_corpus.hpp"

namespace {

using namespace knotstream;

std::vector<trajectory> corpus() { return bench::load_codec_corpus(); }

codec::compress_options options(double bound_mm, std::int64_t latency_us) {
  codec::compress_options o;
  o.config.error_bound_mm = bound_mm;
  o.config.max_latency = std::chrono::microseconds(latency_us);
  return o;
}

}  // namespace

__attribute__((noinline)) void encode_all(const std::vector<trajectory>& c, double bound_mm,
                                          std::vector<codec::encoded_stream>& out) {
  for (const auto& t : c) out.push_back(std::move(*codec::compress_trajectory(t, options(bound_mm, 100'000))));
}

__attribute__((noinline)) std::size_t decode_all(const std::vector<trajectory>& c,
                                                 const std::vector<codec::encoded_stream>& s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < c.size(); ++i) n += codec::decompress_stream(s[i], c[i].frames, {})->frames;
  return n;
}

int main(int argc, char** argv) {
  const auto c = corpus();
  if (c.empty()) {
    std::fprintf(stderr, "corpus not found\n");
    return 2;
  }
  const std::string mode = argc > 1 ? argv[1] : "hash";
  if (mode == "encode" || mode == "decode") {
    const double mm = argc > 2 ? std::atof(argv[2]) : 1.0;
    std::vector<codec::encoded_stream> s;
    encode_all(c, mm, s);
    if (mode == "decode") std::printf("%zu frames decoded\n", decode_all(c, s));
    return 0;
  }
  std::uint64_t h = 1469598103934665603ull, total = 0;
  auto fnv = [&](const std::vector<std::uint8_t>& b) {
    for (auto x : b) h = (h ^ x) * 1099511628211ull;
    total += b.size();
  };
  bool bad = false;
  for (const double mm : {1.0, 5.0, 10.0, 20.0}) {
    for (const std::int64_t lat : {20'000, 100'000, 500'000}) {
      double raw = 0, bytes = 0, max_err = 0;
      std::size_t knots = 0;
      for (const auto& t : c) {
        auto s = codec::compress_trajectory(t, options(mm, lat));
        fnv(s->descriptor);
        for (const auto& r : s->records) fnv(r.bytes);
        auto d = codec::decompress_stream(*s, t.frames, t.labels);
        const auto e = codec::compare(t, *d, mm);
        if (e.violations || e.validity_mismatches || e.max_mm != s->stats.max_error_mm) bad = true;
        raw += double(t.frames * t.marker_count() * 12);
        bytes += double(codec::encoded_bytes(*s));
        max_err = std::max(max_err, s->stats.max_error_mm);
        knots += s->stats.knots;
      }
      std::printf("%.1f cm %3lld ms: %zu knots, %.0f bytes, ratio %.3fx, max err %.4f mm\n", mm / 10,
                  static_cast<long long>(lat / 1000), knots, bytes, raw / bytes, max_err);
    }
  }
  std::printf("fnv1a %016llx over %llu bytes%s\n", static_cast<unsigned long long>(h),
              static_cast<unsigned long long>(total), bad ? ": BOUND VIOLATED" : ", every sample within the bound");
  return bad ? 1 : 0;
}
