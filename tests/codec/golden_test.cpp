// Golden vectors of the stream codec, one file per layout version (tests/codec/golden/README.md):
// a synthetic trajectory computed here from a formula is encoded and must give, record for record,
// the bytes stored in tests/codec/golden/; the stored bytes must decode within the bound, equal to
// decompress_stream's reconstruction bit for bit, and a decoder that joins at a stored sync point
// must give the same samples as one that read every batch. No corpus needed.
//
// These files pin the encoder and the decoder's arithmetic: any change of one bit in a batch, a
// sync point or a decoded sample fails here. Regenerate only for a deliberate change of the
// encoder (never for a released version's layout): KNOTSTREAM_WRITE_CODEC_GOLDEN=1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "sample_agreement.hpp"

using namespace knotstream;
using namespace knotstream::codec;

namespace {

constexpr std::size_t k_frames = 300;
constexpr double k_bound_mm = 1.0;
constexpr std::int64_t k_latency_us = 100'000;  // 10 frames at 100 Hz
constexpr std::uint32_t k_sync_interval = 100;  // sync points before frames 100 and 200

// A small deterministic jitter in [-0.4, 0.4] mm from integer hashing (exact on every machine).
double jitter(std::size_t frame, std::size_t marker, std::uint32_t axis) {
  std::uint32_t h =
      std::uint32_t(frame) * 73856093u ^ std::uint32_t(marker) * 19349663u ^ axis * 83492791u;
  h *= 2654435761u;
  h ^= h >> 15;
  return double(int(h % 2001u) - 1000) / 2500.0;
}

// 4u(1 - u) over each period p of s: arcs like a heel's rise and fall (C0, not C1, at each period).
double arc(double s, double period) {
  const double u = s / period - std::floor(s / period);
  return 4.0 * u * (1.0 - u);
}

// Three markers, 300 frames at 100 Hz, positions from IEEE +, -, *, / and floor only (no libm
// function whose last bit could differ between C libraries):
//  - HEEL walks forward with arcs in z; frame 75 has a NaN coordinate (a one-frame gap);
//  - KNEE is missing at frames 120..149 (a gap, then a run start at 150);
//  - WAND first appears at frame 40 (a run start), moves on a cubic, and jumps 80 mm at 220.
// With `noise`, KNEE's last 50 frames also carry noise of up to ±30 mm, far above the bound: a knot
// at every frame there (version 3's one-frame steps).
trajectory golden_trajectory(bool noise) {
  trajectory t;
  t.rate_hz = 100;
  t.first_frame = 1;
  t.labels = {"HEEL", "KNEE", "WAND"};
  t.resize(k_frames);
  for (std::size_t f = 0; f < k_frames; ++f) {
    const double s = double(f) / 100.0;
    const vec3 heel{1200.0 * s + jitter(f, 0, 0), 100.0 + 5.0 * s * s + jitter(f, 0, 1),
                    60.0 * arc(s, 1.1) + jitter(f, 0, 2)};
    const vec3 knee{1200.0 * s + 30.0 + jitter(f, 1, 0), 150.0 - 8.0 * s + jitter(f, 1, 1),
                    500.0 + 20.0 * arc(s + 0.3, 1.1) + jitter(f, 1, 2)};
    const double c = s - 1.5;
    const vec3 wand{800.0 + 50.0 * c * c * c + jitter(f, 2, 0),
                    300.0 + 120.0 * arc(s, 0.8) + (f >= 220 ? 80.0 : 0.0) + jitter(f, 2, 1),
                    1000.0 - 30.0 * s + jitter(f, 2, 2)};
    vec3 p[3] = {heel, knee, wand};
    if (noise && f >= 250) p[1] = p[1] + vec3{75.0 * jitter(f, 3, 0), 75.0 * jitter(f, 3, 1), 75.0 * jitter(f, 3, 2)};
    for (std::size_t m = 0; m < 3; ++m) {
      t.positions_mm[t.index(f, m)] = p[m];
      t.valid[t.index(f, m)] = 1;
    }
    if (f == 75) t.positions_mm[t.index(f, 0)].x = std::numeric_limits<double>::quiet_NaN();
    if (f >= 120 && f < 150) t.valid[t.index(f, 1)] = 0;
    if (f < 40) t.valid[t.index(f, 2)] = 0;
  }
  return t;
}

struct golden_case {
  const char* file;
  std::uint8_t version;
  std::uint32_t batch_frames;  // 0: one batch per latency window (the default)
  bool noise = false;          // golden_trajectory(noise)
};
// Every layout version this build writes has a file (checked below), plus the daemon's short
// batches (batch-turn staggering) in the current version.
constexpr golden_case k_cases[] = {
    {"stream_v1.hex", 1, 0},
    {"stream_v2.hex", 2, 0},
    {"stream_v2_batch2.hex", 2, 2},
    {"stream_v3.hex", 3, 0},
    {"stream_v3_noise.hex", 3, 0, true},
};

encoded_stream encode(const golden_case& g) {
  compress_options o;
  o.config.error_bound_mm = k_bound_mm;
  o.config.max_latency = std::chrono::microseconds(k_latency_us);
  o.config.batch_frames = g.batch_frames;
  o.config.codec_version = g.version;
  o.sync_interval_frames = k_sync_interval;
  auto s = compress_trajectory(golden_trajectory(g.noise), o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.err().describe());
  return s.ok() ? std::move(*s) : encoded_stream{};
}

// FNV-1a over every (channel, frame) of the decoder's samples: 0 for a missing sample, else 1 and
// the bits of x, y, z (least significant byte first).
std::uint64_t decoded_hash(const knot_decoder& d, std::size_t channels) {
  std::uint64_t h = 1469598103934665603ull;
  const auto put = [&](std::uint8_t b) { h = (h ^ b) * 1099511628211ull; };
  for (std::size_t c = 0; c < channels; ++c)
    for (std::size_t f = 0; f < k_frames; ++f) {
      const auto p = d.sample(c, std::int64_t(f));
      put(p ? 1 : 0);
      if (!p) continue;
      for (const double v : {p->x, p->y, p->z}) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &v, sizeof bits);
        for (int i = 0; i < 8; ++i) put(std::uint8_t(bits >> (8 * i)));
      }
    }
  return h;
}

std::string to_hex(const std::vector<std::uint8_t>& b) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (auto x : b) {
    s += digits[x >> 4];
    s += digits[x & 15];
  }
  return s.empty() ? "-" : s;
}

std::vector<std::uint8_t> from_hex(const std::string& s) {
  std::vector<std::uint8_t> b;
  if (s == "-") return b;
  const auto nibble = [](char c) { return c <= '9' ? c - '0' : c - 'a' + 10; };
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    b.push_back(std::uint8_t(nibble(s[i]) * 16 + nibble(s[i + 1])));
  return b;
}

// The golden file's lines without comments: descriptor, one line per record, decoded hash.
std::vector<std::string> golden_lines(const encoded_stream& s, std::uint64_t decoded) {
  std::vector<std::string> lines{"descriptor " + to_hex(s.descriptor)};
  for (const auto& r : s.records) {
    if (r.type == stream_record::kind::batch) {
      lines.push_back("batch " + std::to_string(r.last_frame) + " " + std::to_string(r.knots) +
                      " " + to_hex(r.bytes));
    } else {
      lines.push_back("sync " + std::to_string(r.last_frame) + " " + to_hex(r.bytes));
    }
  }
  std::ostringstream h;
  h << "decoded " << std::hex << decoded;
  lines.push_back(h.str());
  return lines;
}

// Reads a golden file back into a stream (records) and its decoded hash line.
encoded_stream parse_golden(const std::vector<std::string>& lines, std::string& decoded) {
  encoded_stream s;
  for (const auto& line : lines) {
    std::istringstream in(line);
    std::string kind, hex;
    in >> kind;
    if (kind == "descriptor") {
      in >> hex;
      s.descriptor = from_hex(hex);
    } else if (kind == "batch") {
      stream_record r;
      in >> r.last_frame >> r.knots >> hex;
      r.bytes = from_hex(hex);
      s.records.push_back(std::move(r));
    } else if (kind == "sync") {
      stream_record r;
      r.type = stream_record::kind::sync;
      in >> r.last_frame >> hex;
      r.bytes = from_hex(hex);
      s.records.push_back(std::move(r));
    } else if (kind == "decoded") {
      in >> decoded;
    } else {
      ADD_FAILURE() << "unknown golden line: " << line.substr(0, 60);
    }
  }
  return s;
}

std::filesystem::path golden_path(const golden_case& g) {
  return std::filesystem::path(KNOTSTREAM_CODEC_GOLDEN_DIR) / g.file;
}

std::vector<std::string> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  return lines;
}

result<knot_decoder> decode_all(const encoded_stream& s) {
  auto d = knot_decoder::create(s.descriptor);
  if (!d) return d.err();
  for (const auto& r : s.records) {
    if (r.type != stream_record::kind::batch) continue;
    if (auto k = d->decode_batch(r.bytes); !k) return k.err();
  }
  return d;
}

void write_golden(const golden_case& g, const std::vector<std::string>& lines) {
  std::ofstream out(golden_path(g));
  out << "# knotstream codec golden vector: codec version " << int(g.version) << ", batch_frames "
      << g.batch_frames << " (0: one batch per latency window)\n"
      << "# tests/codec/golden_test.cpp's golden_trajectory(" << (g.noise ? "noise" : "") << "), " << k_bound_mm << " mm, "
      << k_latency_us / 1000 << " ms, a sync point every " << k_sync_interval << " frames.\n"
      << "# Lines: descriptor <hex>; batch <last_frame> <knots> <payload hex>; sync <last_frame> "
         "<hex>;\n"
      << "# decoded <FNV-1a of every decoded sample>. Regenerate only deliberately: see "
         "README.md.\n";
  for (const auto& l : lines) out << l << "\n";
  if (!out) ADD_FAILURE() << "cannot write " << golden_path(g);
}

}  // namespace

TEST(CodecGolden, EveryWrittenVersionHasAGoldenFile) {
  for (unsigned v = k_codec_oldest_version; v <= k_codec_version; ++v) {
    bool found = false;
    for (const auto& g : k_cases) found = found || (g.version == v && g.batch_frames == 0);
    EXPECT_TRUE(found) << "codec version " << v << " has no golden vector in tests/codec/golden/";
  }
}

TEST(CodecGolden, EncoderGivesTheStoredBytes) {
  const bool write = std::getenv("KNOTSTREAM_WRITE_CODEC_GOLDEN") != nullptr;
  for (const auto& g : k_cases) {
    SCOPED_TRACE(g.file);
    const auto s = encode(g);
    auto d = decode_all(s);
    ASSERT_TRUE(d.ok()) << d.err().describe();
    const auto fresh = golden_lines(s, decoded_hash(*d, 3));
    if (write) write_golden(g, fresh);
    const auto stored = read_lines(golden_path(g));
    ASSERT_FALSE(stored.empty()) << "missing " << golden_path(g);
    for (std::size_t i = 0; i < std::max(stored.size(), fresh.size()); ++i) {
      const std::string a = i < stored.size() ? stored[i] : "(none)",
                        b = i < fresh.size() ? fresh[i] : "(none)";
      ASSERT_EQ(a, b) << "record line " << i
                      << " differs (stored first): the encoder's output changed";
    }
  }
  if (write)
    GTEST_SKIP() << "golden vectors rewritten under " << KNOTSTREAM_CODEC_GOLDEN_DIR
                 << ": review git diff";
}

TEST(CodecGolden, StoredBytesDecodeWithinTheBound) {
  for (const auto& g : k_cases) {
    SCOPED_TRACE(g.file);
    const auto t = golden_trajectory(g.noise);
    std::string want_hash;
    const auto s = parse_golden(read_lines(golden_path(g)), want_hash);
    auto desc = parse_descriptor(s.descriptor);
    ASSERT_TRUE(desc.ok()) << desc.err().describe();
    EXPECT_EQ(desc->version, g.version);
    EXPECT_EQ(desc->channel_count, 3u);
    auto d = decode_all(s);
    ASSERT_TRUE(d.ok()) << d.err().describe();
    EXPECT_EQ(d->decoded_through(), std::int64_t(k_frames) - 1);
    std::ostringstream h;
    h << std::hex << decoded_hash(*d, 3);
    EXPECT_EQ(h.str(), want_hash) << "the decoder's reconstruction of the stored bytes changed";
    std::size_t present = 0;
    for (std::size_t f = 0; f < k_frames; ++f)
      for (std::size_t m = 0; m < 3; ++m) {
        const auto p = d->sample(m, std::int64_t(f));
        const bool valid = t.is_valid(f, m) && t.at(f, m).finite();
        ASSERT_EQ(p.has_value(), valid) << "frame " << f << " marker " << m;
        if (!p) continue;
        ++present;
        EXPECT_LE(distance(*p, t.at(f, m)), k_bound_mm) << "frame " << f << " marker " << m;
      }
    EXPECT_EQ(present, 3 * k_frames - 1 - 30 - 40);  // the NaN, KNEE's gap, WAND's late start
    // The whole-recording decoder (a basis table, x and y in one register) agrees bit for bit.
    const auto agree = test::compare_decompress_with_sample(s, k_frames);
    EXPECT_EQ(agree.present, present);
    EXPECT_EQ(agree.validity, 0u);
    EXPECT_EQ(agree.differ, 0u);
  }
}

TEST(CodecGolden, StoredSyncPointsGiveTheSameSamples) {
  for (const auto& g : k_cases) {
    SCOPED_TRACE(g.file);
    std::string ignored;
    const auto s = parse_golden(read_lines(golden_path(g)), ignored);
    auto full = decode_all(s);
    ASSERT_TRUE(full.ok()) << full.err().describe();
    std::size_t syncs = 0;
    for (std::size_t i = 0; i < s.records.size(); ++i) {
      if (s.records[i].type != stream_record::kind::sync) continue;
      ++syncs;
      auto late = knot_decoder::create(s.descriptor);
      ASSERT_TRUE(late.ok());
      ASSERT_TRUE(late->apply_sync(s.records[i].bytes).ok());
      for (std::size_t j = i + 1; j < s.records.size(); ++j) {
        if (s.records[j].type != stream_record::kind::batch) continue;
        ASSERT_TRUE(late->decode_batch(s.records[j].bytes).ok()) << "record " << j;
      }
      for (std::size_t m = 0; m < 3; ++m)
        for (std::int64_t f = s.records[i].last_frame + 1; f < std::int64_t(k_frames); ++f) {
          const auto a = full->sample(m, f), b = late->sample(m, f);
          ASSERT_EQ(a.has_value(), b.has_value()) << "frame " << f << " marker " << m;
          if (a) {
            EXPECT_EQ(std::memcmp(&*a, &*b, sizeof(vec3)), 0) << "frame " << f << " marker " << m;
          }
        }
    }
    EXPECT_EQ(syncs, 2u);
  }
}
