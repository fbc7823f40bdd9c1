// The codec test vectors of docs/test-vectors/ (README.md there): the expected decode, as CSV, of
// the codec golden streams in tests/codec/golden/, and the input of the recording vectors.
//
//   codec_vectors GOLDEN_DIR OUT_DIR
//
// reads GOLDEN_DIR/stream_v1.hex, stream_v2.hex, stream_v2_batch2.hex, stream_v3.hex and
// stream_v3_noise.hex and writes into OUT_DIR:
//   codec-v1.csv, codec-v2.csv, codec-v2-batch2.csv, codec-v3.csv, codec-v3-noise.csv
//                               every frame index 0 .. the last batch's last frame, decoded with
//                               knot_decoder from the descriptor and every batch (sync points
//                               skipped), written by formats::write_csv (labels M0, M1, ...);
//   stream-input.trc            codec-v2's decode as TRC with the golden trajectory's labels: the
//                               input `knotstream compress` turns into the .ksr vectors.
// It also checks that a decoder joining at each sync point gives the same samples, bit for bit,
// from the sync point's next frame on. Exit 0 on success, 1 with a message otherwise.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "knotstream/formats/csv.hpp"
#include "knotstream/formats/trc.hpp"

using namespace knotstream;

namespace {

struct failure {
  std::string what;
};

std::vector<std::uint8_t> from_hex(const std::string& s) {
  if (s.size() % 2 != 0) throw failure{"odd hex length"};
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i < s.size(); i += 2) out.push_back(std::uint8_t(std::stoul(s.substr(i, 2), nullptr, 16)));
  return out;
}

// The golden file's stream (tests/codec/golden/README.md: descriptor, batch and sync lines).
codec::encoded_stream read_golden(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw failure{"cannot read " + path.string()};
  codec::encoded_stream s;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string word, hex;
    ls >> word;
    if (word == "descriptor") {
      ls >> hex;
      s.descriptor = from_hex(hex);
    } else if (word == "batch" || word == "sync") {
      codec::stream_record r;
      r.type = word == "batch" ? codec::stream_record::kind::batch : codec::stream_record::kind::sync;
      ls >> r.last_frame;
      if (word == "batch") ls >> r.knots;
      ls >> hex;
      r.bytes = from_hex(hex);
      s.records.push_back(std::move(r));
    }
  }
  if (s.descriptor.empty()) throw failure{path.string() + ": no descriptor"};
  return s;
}

std::int64_t decoded_through(const codec::encoded_stream& s) {
  auto dec = codec::knot_decoder::create(s.descriptor);
  if (!dec) throw failure{dec.err().describe()};
  for (const auto& r : s.records)
    if (r.type == codec::stream_record::kind::batch)
      if (auto k = dec->decode_batch(r.bytes); !k) throw failure{k.err().describe()};
  return dec->decoded_through();
}

// A decoder started at each sync point decodes the later batches to the same samples.
void check_late_join(const codec::encoded_stream& s, const trajectory& full) {
  for (std::size_t at = 0; at < s.records.size(); ++at) {
    if (s.records[at].type != codec::stream_record::kind::sync) continue;
    auto dec = codec::knot_decoder::create(s.descriptor);
    if (!dec) throw failure{dec.err().describe()};
    if (auto ok = dec->apply_sync(s.records[at].bytes); !ok) throw failure{ok.err().describe()};
    const std::int64_t from = dec->decoded_through() + 1;
    for (std::size_t i = at + 1; i < s.records.size(); ++i)
      if (s.records[i].type == codec::stream_record::kind::batch)
        if (auto k = dec->decode_batch(s.records[i].bytes); !k) throw failure{k.err().describe()};
    for (std::int64_t f = from; f < std::int64_t(full.frames); ++f)
      for (std::size_t c = 0; c < full.marker_count(); ++c) {
        const auto p = dec->sample(c, f);
        const std::size_t i = full.index(std::size_t(f), c);
        const bool same = p ? full.valid[i] && std::memcmp(&*p, &full.positions_mm[i], sizeof(vec3)) == 0 : !full.valid[i];
        if (!same) throw failure{"late join at sync " + std::to_string(at) + ": frame " + std::to_string(f) + " differs"};
      }
  }
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw failure{"cannot write " + path.string()};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: codec_vectors GOLDEN_DIR OUT_DIR\n");
    return 2;
  }
  const std::filesystem::path golden = argv[1], out = argv[2];
  try {
    for (const std::string name : {"v1", "v2", "v2_batch2", "v3", "v3_noise"}) {
      const auto s = read_golden(golden / ("stream_" + name + ".hex"));
      const auto frames = std::size_t(decoded_through(s) + 1);
      auto t = codec::decompress_stream(s, frames, {});
      if (!t) throw failure{t.err().describe()};
      check_late_join(s, *t);
      std::string csv = "codec-" + name + ".csv";
      std::replace(csv.begin(), csv.end(), '_', '-');
      write_file(out / csv, formats::write_csv(*t));
      if (name == "v2") {
        t->labels = {"HEEL", "KNEE", "WAND"};
        auto trc = formats::write_trc(*t);
        if (!trc) throw failure{trc.err().describe()};
        write_file(out / "stream-input.trc", *trc);
      }
    }
  } catch (const failure& f) {
    std::fprintf(stderr, "codec_vectors: %s\n", f.what.c_str());
    return 1;
  }
  return 0;
}
