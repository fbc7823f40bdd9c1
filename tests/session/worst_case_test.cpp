// Input the codec cannot model (docs/resampling.md, "Input the codec cannot model"): noise far
// above the bound (Gaussian and uniform), a marker set seen every other frame, a one-frame recording. The file that
// `knotstream compress` writes (compress_to_recording, version 2) is never more than 1.1 x the
// samples stored plainly at the bound's grid step, plus its DESCRIPTOR record; and it decodes
// within the bound, with its gaps where the source has them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/test/session_check.hpp"

namespace knotstream::session {
namespace {

// The plain store the bound is measured against: per channel and axis, the integers
// round(x / q) (q = 1.1 x ErrLim, the stream codec's grid step) in the fixed bit width of their
// range, with a 5-byte header (offset, width); a presence bit per frame for a channel with gaps.
std::uint64_t plain_bytes(const trajectory& t, double bound_mm) {
  const double q = 1.1 * bound_mm;
  std::uint64_t bits = 0;
  for (std::size_t m = 0; m < t.marker_count(); ++m) {
    std::size_t present = 0;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (std::size_t f = 0; f < t.frames; ++f) {
      if (!t.is_valid(f, m)) continue;
      ++present;
      const vec3 p = t.at(f, m);
      const double v[3] = {std::nearbyint(p.x / q), std::nearbyint(p.y / q), std::nearbyint(p.z / q)};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], v[a]);
        hi[a] = std::max(hi[a], v[a]);
      }
    }
    if (present < t.frames) bits += t.frames;
    if (present == 0) continue;
    for (int a = 0; a < 3; ++a) bits += present * std::uint64_t(std::ceil(std::log2(hi[a] - lo[a] + 1))) + 40;
  }
  return (bits + 7) / 8;
}

// A deterministic generator (no std:: distribution, whose algorithm is the library's choice).
struct noise_source {
  std::uint64_t s;
  double uniform() {  // [0, 1)
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) * 0x1.0p-53;
  }
  double gauss() {  // Box-Muller
    const double u = 1.0 - uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }
};

trajectory make(std::size_t frames, std::size_t markers) {
  trajectory t;
  t.rate_hz = 100;
  t.first_frame = 1;
  for (std::size_t m = 0; m < markers; ++m) t.labels.push_back("M" + std::to_string(m));
  t.resize(frames);
  return t;
}

// 10 markers at rest 30 s, each coordinate plus `noise()` (mm).
template <class Noise>
trajectory at_rest_with(Noise noise) {
  trajectory t = make(3000, 10);
  for (std::size_t f = 0; f < t.frames; ++f)
    for (std::size_t m = 0; m < 10; ++m) {
      const vec3 c{100.0 * double(m), 500.0 - 40.0 * double(m), 1000.0};
      t.positions_mm[t.index(f, m)] = c + vec3{noise(), noise(), noise()};
      t.valid[t.index(f, m)] = 1;
    }
  return t;
}

// Gaussian noise of sigma 10 mm.
trajectory white_noise() {
  noise_source n{7};
  return at_rest_with([&] { return 10.0 * n.gauss(); });
}

// Uniform noise of +-20 mm.
trajectory uniform_noise() {
  noise_source n{11};
  return at_rest_with([&] { return 40.0 * n.uniform() - 20.0; });
}

// 10 markers in smooth motion, each seen on every other frame (alternating by marker).
trajectory every_other_frame() {
  trajectory t = make(3000, 10);
  for (std::size_t f = 0; f < t.frames; ++f)
    for (std::size_t m = 0; m < 10; ++m) {
      const double s = double(f) / 100.0, k = double(m);
      t.positions_mm[t.index(f, m)] = {300.0 * std::sin(1.3 * s + k), 200.0 * std::cos(0.9 * s + k),
                                       1000.0 + 100.0 * std::sin(2.1 * s)};
      t.valid[t.index(f, m)] = (f + m) % 2 == 0 ? 1 : 0;
    }
  return t;
}

trajectory one_frame() {
  trajectory t = make(1, 10);
  for (std::size_t m = 0; m < 10; ++m) {
    t.positions_mm[t.index(0, m)] = {123.4 * double(m), -55.5 * double(m), 987.6};
    t.valid[t.index(0, m)] = 1;
  }
  return t;
}

void expect_bounded(const trajectory& t, double bound_mm) {
  SCOPED_TRACE(testing::Message() << bound_mm << " mm");
  pipeline_config pc;
  pc.error_bound_mm = bound_mm;
  pc.sync_interval = std::chrono::seconds(10);  // `knotstream compress`'s defaults
  pc.time_interval = pc.sync_interval;
  auto id = source_identity::of(t);
  id.device_model = "file";
  id.device_serial = "worst case";
  auto file = compress_to_recording(t, pc, id);
  ASSERT_TRUE(file.ok()) << file.err().describe();

  protocol::recording_reader reader;
  std::vector<protocol::record> records;
  std::vector<std::uint64_t> sizes;
  (void)reader.feed(file->bytes, records, &sizes);
  ASSERT_FALSE(reader.failure());
  ASSERT_EQ(reader.version(), 2);
  std::uint64_t descriptor = 0;
  for (std::size_t i = 0; i < records.size(); ++i)
    if (std::holds_alternative<protocol::descriptor>(records[i].body)) descriptor += sizes[i];
  ASSERT_GT(descriptor, 0u);

  const std::uint64_t plain = plain_bytes(t, bound_mm);
  EXPECT_LE(double(file->bytes.size() - descriptor), 1.1 * double(plain))
      << file->bytes.size() << " file bytes, " << descriptor << " of them the DESCRIPTOR, against "
      << plain << " bytes stored plainly";

  const auto d = test::decode_session(records);
  ASSERT_TRUE(d.ended) << d.error;
  std::size_t valid = 0;
  for (std::size_t f = 0; f < t.frames; ++f)
    for (std::size_t m = 0; m < t.marker_count(); ++m) valid += t.is_valid(f, m) ? 1 : 0;
  EXPECT_EQ(test::expect_matches(d, t, bound_mm), valid);
}

TEST(WorstCase, WhiteNoiseFarAboveTheBound) {
  const auto t = white_noise();
  for (double e : {0.01, 0.1, 1.0}) expect_bounded(t, e);
}

// Uniform noise is the hardest: a fixed-width store of it wastes nothing. Far above the bound (20
// times and more); at 4 times it is not (docs/resampling.md).
TEST(WorstCase, UniformNoiseFarAboveTheBound) {
  const auto t = uniform_noise();
  for (double e : {0.01, 0.1, 1.0}) expect_bounded(t, e);
}

TEST(WorstCase, AMarkerSetSeenEveryOtherFrame) {
  const auto t = every_other_frame();
  for (double e : {0.1, 1.0, 10.0}) expect_bounded(t, e);
}

TEST(WorstCase, AOneFrameRecording) {
  const auto t = one_frame();
  for (double e : {0.1, 1.0, 10.0}) expect_bounded(t, e);
}

}  // namespace
}  // namespace knotstream::session
