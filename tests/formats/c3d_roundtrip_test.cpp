// C3D -> write_c3d -> read_c3d gives back the same recording, for every corpus file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

using knotstream::trajectory;
using knotstream::vec3;
using knotstream::formats::c3d_storage;
using knotstream::formats::c3d_write_options;
using knotstream::formats::read_c3d;
using knotstream::formats::write_c3d;

void expect_identical(const trajectory& a, const trajectory& b) {
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_EQ(a.original_units, b.original_units);
  ASSERT_EQ(a.valid, b.valid);
  for (std::size_t i = 0; i < a.positions_mm.size(); ++i) {
    if (a.valid[i]) {
      ASSERT_EQ(a.positions_mm[i], b.positions_mm[i]) << "sample " << i;
    }
  }
}

class C3dRoundTrip : public testing::TestWithParam<std::filesystem::path> {};

TEST_P(C3dRoundTrip, WriteThenReadIsIdentical) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto bytes = knotstream::test::read_bytes(GetParam());
  auto original = read_c3d(bytes);
  ASSERT_TRUE(original.ok()) << original.err().describe();
  // Float files are rewritten as float; int16 files as int16 with their own scale, which
  // reproduces every value exactly (float storage would round them to float32).
  c3d_write_options options;
  if (original->info.storage == c3d_storage::int16) {
    options.storage = c3d_storage::int16;
    options.int16_scale = original->info.point_scale;
  }
  auto written = write_c3d(original->points, options);
  ASSERT_TRUE(written.ok()) << written.err().describe();
  EXPECT_EQ(written->size() % 512, 0U);
  auto again = read_c3d(*written);
  ASSERT_TRUE(again.ok()) << again.err().describe();
  // No new warnings (the clamp and count mismatches of the original are repaired by writing).
  for (const auto& w : again->points.warnings) {
    EXPECT_NE(std::find(original->points.warnings.begin(), original->points.warnings.end(), w),
              original->points.warnings.end())
        << w;
  }
  EXPECT_EQ(again->info.storage, options.storage);
  expect_identical(original->points, again->points);
}

INSTANTIATE_TEST_SUITE_P(Corpus, C3dRoundTrip,
                         testing::ValuesIn(knotstream::test::corpus_files(".c3d")),
                         [](const auto& info) { return knotstream::test::test_name(info.param); });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(C3dRoundTrip);

// mm -> float32 metres -> mm. The volatile keeps GCC 12's SLP vectoriser from dropping the
// double -> float -> double rounding (it does at -O2 when x and y are rounded side by side).
double from_f32_m(double mm) {
  volatile float m = float(mm / 1000);
  return double(m) * 1000;
}

trajectory synthetic(std::size_t frames, std::size_t markers) {
  trajectory t;
  t.rate_hz = 120;
  t.first_frame = 7;
  for (std::size_t m = 0; m < markers; ++m) t.labels.push_back("M" + std::to_string(m));
  t.resize(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    for (std::size_t m = 0; m < markers; ++m) {
      const std::size_t i = t.index(f, m);
      if ((f + m) % 7 == 3) continue;  // a gap
      t.positions_mm[i] = vec3{f * 0.5 + double(m), -1.25 * double(m), 100.0 + double(f)};
      t.valid[i] = 1;
    }
  }
  return t;
}

TEST(C3dWriter, MoreThan65535FramesUseTrialFields) {
  auto t = synthetic(70000, 1);
  t.first_frame = 1;
  auto bytes = write_c3d(t);
  ASSERT_TRUE(bytes.ok()) << bytes.err().describe();
  auto back = read_c3d(*bytes);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_EQ(back->info.header_last_frame, 65535);
  EXPECT_EQ(back->points.frames, 70000U);
  EXPECT_EQ(back->points.first_frame, 1);
  expect_identical(t, back->points);
}

TEST(C3dWriter, ManyLabelsSplitIntoLabels2AndBeyond) {
  auto t = synthetic(3, 600);
  auto bytes = write_c3d(t);
  ASSERT_TRUE(bytes.ok()) << bytes.err().describe();
  auto back = read_c3d(*bytes);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_NE(back->info.parameter("POINT", "LABELS3"), nullptr);
  expect_identical(t, back->points);
}

TEST(C3dWriter, MetresStayMetresAndZeroBasedFramesSurvive) {
  auto t = synthetic(10, 3);
  t.original_units = "m";
  t.first_frame = 0;
  // Values a metre file can hold: float32 metres times 1000.
  for (auto& p : t.positions_mm) p = vec3{from_f32_m(p.x), from_f32_m(p.y), from_f32_m(p.z)};
  auto bytes = write_c3d(t);
  ASSERT_TRUE(bytes.ok());
  auto back = read_c3d(*bytes);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_EQ(back->points.original_units, "m");
  expect_identical(t, back->points);
}

TEST(C3dWriter, RejectsWhatC3dCannotHold) {
  auto t = synthetic(2, 2);
  t.labels[0] = std::string(300, 'x');
  EXPECT_FALSE(write_c3d(t).ok());
  t = synthetic(2, 2);
  t.first_frame = -1;
  EXPECT_FALSE(write_c3d(t).ok());
  t = synthetic(2, 2);
  c3d_write_options tight{c3d_storage::int16, 0.001};  // 32767 * 0.001 mm < 100 mm
  auto r = write_c3d(t, tight);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.err().message.find("int16"), std::string::npos);
}

TEST(C3dWriter, AutomaticInt16ScaleKeepsValuesWithinHalfAStep) {
  const auto t = synthetic(50, 4);
  auto bytes = write_c3d(t, {c3d_storage::int16, 0});
  ASSERT_TRUE(bytes.ok());
  auto back = read_c3d(*bytes);
  ASSERT_TRUE(back.ok());
  const double step = back->info.point_scale;
  ASSERT_GT(step, 0);
  ASSERT_EQ(back->points.valid, t.valid);
  for (std::size_t i = 0; i < t.positions_mm.size(); ++i) {
    if (!t.valid[i]) continue;
    EXPECT_LE(std::abs(back->points.positions_mm[i].z - t.positions_mm[i].z), step / 2 * 1.0001);
  }
}

}  // namespace
