// live_decode_count: what one live client's decoding costs on the stress scenario's stream
// (docs/performance.md, "Client decoding"). Builds the stress recording (1000 Hz × 200 markers
// tiled from the corpus, as e2e_bench does), runs it through session_pipeline with the daemon's
// defaults at 5 mm (KNOTS every 10 frames), then decodes the records with session::sample_decoder,
// every frame of every channel, as e2e_bench's clients do. Not a Google Benchmark: the decoding
// is in `decode_all`, so callgrind can count its instructions alone (load-independent):
//
//   valgrind --tool=callgrind --toggle-collect='*decode_all*' build/lead/bench/e2e/live_decode_count 1
//
// Without valgrind it prints the best of `passes` wall-clock passes as ns per sample and per batch.
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/daemon/config.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/session/session_pipeline.hpp"
#include "tiled_recording.hpp"

namespace {

namespace fs = std::filesystem;
using namespace knotstream;

std::int64_t now_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return std::int64_t(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

/// The stress stream's records, decoded from their wire bytes (as a client receives them).
std::vector<protocol::record> stress_records(double seconds) {
  const char* env = std::getenv("KNOTSTREAM_CORPUS_DIR");
  const fs::path corpus = env ? fs::path(env) : fs::path(KNOTSTREAM_DEFAULT_CORPUS_DIR);
  std::vector<bench::tile_source> sources;
  for (const auto& name : bench::default_tile_sources()) {
    auto t = formats::load_recording(corpus / name);
    if (!t) throw std::runtime_error(t.err().describe());
    sources.push_back({fs::path(name).stem().string(), std::move(*t)});
  }
  bench::tile_options to;
  to.markers = 200;
  to.rate_hz = 1000;
  auto tiled = bench::make_tiled_recording(sources, to);
  const trajectory& t = tiled.recording;
  if (t.frames == 0) throw std::runtime_error("a source is shorter than the window");

  daemon::codec_config cc;  // knotstreamd's defaults at 5 mm (batch_interval auto)
  cc.error_bound_mm = 5.0;
  const session::pipeline_config pc = daemon::pipeline_config_for(cc);
  auto id = session::source_identity::of(t);
  id.device_model = "replay";
  id.device_serial = "";
  auto p = session::session_pipeline::create(pc, id);
  if (!p) throw std::runtime_error(p.err().describe());
  std::vector<session::logged_record> logged;
  const auto frames = std::size_t(seconds * t.rate_hz);
  for (std::size_t i = 0; i < frames; ++i) {
    frame f = t.frame_at(i % t.frames);
    f.counter = i + 1;
    f.host_time_ns = std::int64_t(i) * 1'000'000;
    p->push(f, f.host_time_ns, logged);
  }
  p->finish(protocol::end_reason::source_ended, logged);
  std::vector<std::uint8_t> bytes;
  for (const auto& r : logged) bytes.insert(bytes.end(), r.bytes->begin(), r.bytes->end());
  protocol::record_decoder dec{protocol::decoder_options{false, protocol::k_max_body_length, true}};
  std::vector<protocol::record> out;
  if (dec.feed(bytes, out).status != protocol::decode_status::need_more)
    throw std::runtime_error("the pipeline's records do not decode");
  return out;
}

struct totals {
  std::size_t samples = 0, batches = 0;
};

[[gnu::noinline]] totals decode_all(const std::vector<protocol::record>& records) {
  session::sample_decoder d;
  std::vector<session::decoded_frame> out;
  totals n;
  for (const auto& r : records) {
    out.clear();
    if (!d.on_record(r, out).ok()) throw std::runtime_error("a record did not decode");
    for (const auto& f : out) n.samples += f.positions_mm.size();
    if (std::holds_alternative<protocol::knots>(r.body)) ++n.batches;
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const int passes = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
    const auto records = stress_records(4.0);
    double best = 1e300;
    totals n;
    for (int i = 0; i < passes; ++i) {
      const std::int64_t t0 = now_ns();
      n = decode_all(records);
      best = std::min(best, double(now_ns() - t0));
    }
    std::printf("live_decode_count: %zu records, %zu KNOTS, %zu samples; best of %d: %.2f ns/sample, "
                "%.1f us/batch (%.1f M samples/s)\n",
                records.size(), n.batches, n.samples, passes, best / double(n.samples),
                best / 1e3 / double(n.batches), double(n.samples) / best * 1e3);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "live_decode_count: error: %s\n", e.what());
    return 2;
  }
}
