// TRC: the real SprintMotion.trc, hand-written snippets with gaps, and round trips.
#include <gtest/gtest.h>

#include <string>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/trc.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

using knotstream::trajectory;
using knotstream::vec3;
using knotstream::formats::read_trc;
using knotstream::formats::write_trc;

std::string read_text(const std::string& name) {
  const auto b = knotstream::test::read_bytes(knotstream::test::corpus_file(name));
  return {b.begin(), b.end()};
}

void expect_identical(const trajectory& a, const trajectory& b) {
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.first_frame, b.first_frame);
  ASSERT_EQ(a.valid, b.valid);
  for (std::size_t i = 0; i < a.positions_mm.size(); ++i) {
    if (a.valid[i]) {
      ASSERT_EQ(a.positions_mm[i], b.positions_mm[i]) << "sample " << i;
    }
  }
}

TEST(Trc, ReadsSprintMotion) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto r = read_trc(read_text("SprintMotion.trc"));
  ASSERT_TRUE(r.ok()) << r.err().describe();
  const auto& t = r->points;
  EXPECT_EQ(t.frames, 788U);
  ASSERT_EQ(t.marker_count(), 59U);
  EXPECT_EQ(t.rate_hz, 250.0);
  EXPECT_EQ(t.first_frame, 1);
  EXPECT_EQ(t.original_units, "mm");
  EXPECT_EQ(t.labels[0], "C7");
  EXPECT_EQ(t.labels[5], "R.Scapula");
  EXPECT_TRUE(t.warnings.empty()) << t.warnings.front();
  // Row 1 as printed in the file: 161.60107 69.74284 728.04388 for C7.
  EXPECT_EQ(t.at(0, 0), (vec3{161.60107, 69.74284, 728.04388}));
  EXPECT_EQ(t.at(0, 1), (vec3{-71.17736, 64.48978, 745.98181}));
  for (std::size_t m = 0; m < t.marker_count(); ++m) EXPECT_EQ(t.valid_count(m), 788U);
}

TEST(Trc, SprintMotionRoundTripIsIdentical) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto r = read_trc(read_text("SprintMotion.trc"));
  ASSERT_TRUE(r.ok());
  auto text = write_trc(r->points);
  ASSERT_TRUE(text.ok());
  auto back = read_trc(*text);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_TRUE(back->points.warnings.empty());
  expect_identical(r->points, back->points);
}

// The marker channels of t (TRC holds no model outputs).
trajectory markers_of(const trajectory& t) {
  trajectory m;
  m.rate_hz = t.rate_hz;
  m.first_frame = t.first_frame;
  m.original_units = t.original_units;
  std::vector<std::size_t> keep;
  for (std::size_t c = 0; c < t.marker_count(); ++c) {
    if (knotstream::is_model_output(t.kind(c))) continue;
    keep.push_back(c);
    m.labels.push_back(t.labels[c]);
  }
  m.resize(t.frames);
  for (std::size_t f = 0; f < t.frames; ++f) {
    for (std::size_t k = 0; k < keep.size(); ++k) {
      m.positions_mm[m.index(f, k)] = t.at(f, keep[k]);
      m.valid[m.index(f, k)] = t.valid[t.index(f, keep[k])];
    }
  }
  return m;
}

TEST(Trc, C3dThroughTrcIsIdentical) {
  KNOTSTREAM_REQUIRE_CORPUS();
  // Gaps in all three conventions, metres, a 0-based first frame.
  for (const char* name : {"pyCGM2_CGM24_Walking01.c3d", "Capture0002.c3d", "kinematics_basket_sprint.c3d"}) {
    auto c = knotstream::formats::read_c3d(knotstream::test::read_bytes(knotstream::test::corpus_file(name)));
    ASSERT_TRUE(c.ok());
    c->points = markers_of(c->points);
    auto text = write_trc(c->points);
    ASSERT_TRUE(text.ok());
    auto back = read_trc(*text);
    ASSERT_TRUE(back.ok()) << back.err().describe();
    expect_identical(c->points, back->points);
  }
}

constexpr const char* k_small =
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\r\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n"
    "60.00\t60.00\t3\t2\tm\t60.00\t10\t3\r\n"
    "Frame#\tTime\tA\t\t\tB\t\t\r\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\r\n"
    "\r\n"
    "10\t0.000\t1.5\t2\t3\t\t\t\r\n"
    "11\t0.017\t1.25\t2\t3\t4\t5\t6\r\n"
    "12\t0.033\t1\t2\r\n";

TEST(Trc, EmptyCellsAreMissingAndMetresBecomeMillimetres) {
  auto r = read_trc(k_small);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  const auto& t = r->points;
  ASSERT_EQ(t.frames, 3U);
  EXPECT_EQ(t.first_frame, 10);
  EXPECT_EQ(t.rate_hz, 60.0);
  EXPECT_EQ(t.original_units, "m");
  EXPECT_EQ(t.labels, (std::vector<std::string>{"A", "B"}));
  EXPECT_TRUE(t.is_valid(0, 0));
  EXPECT_EQ(t.at(0, 0), (vec3{1500, 2000, 3000}));
  EXPECT_FALSE(t.is_valid(0, 1));
  EXPECT_TRUE(t.is_valid(1, 1));
  EXPECT_EQ(t.at(1, 1), (vec3{4000, 5000, 6000}));
  EXPECT_FALSE(t.is_valid(2, 0));  // z cell absent
  EXPECT_FALSE(t.is_valid(2, 1));
}

TEST(Trc, MismatchedCountsAreWarnings) {
  std::string s = k_small;
  s.replace(s.find("\t3\t2\tm"), 6, "\t9\t5\tm");
  auto r = read_trc(s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->points.frames, 3U);
  EXPECT_EQ(r->points.warnings.size(), 2U);
}

// SprintMotion.trc with line 4 naming only its first 30 of 59 markers (the layout of a file
// whose header says NumMarkers 66 over 33 names): the unnamed columns are kept, not dropped.
TEST(Trc, UnnamedColumnsAreKeptWithGeneratedLabels) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const std::string full = read_text("SprintMotion.trc");
  auto original = read_trc(full);
  ASSERT_TRUE(original.ok());
  // Cut line 4 after the 30th label (each label is followed by three tabs).
  const std::size_t line4 = full.find("Frame#");
  const std::size_t end4 = full.find('\n', line4);
  std::size_t cut = line4;
  for (int tabs = 0; tabs < 2 + 3 * 30; ++tabs) cut = full.find('\t', cut) + 1;
  const std::string text = full.substr(0, cut - 1) + "\r" + full.substr(end4);
  auto r = read_trc(text);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  const auto& t = r->points;
  ASSERT_EQ(t.marker_count(), 59U);
  for (std::size_t m = 0; m < 30; ++m) EXPECT_EQ(t.labels[m], original->points.labels[m]);
  EXPECT_EQ(t.labels[30], "point_31");
  EXPECT_EQ(t.labels[58], "point_59");
  ASSERT_EQ(t.warnings.size(), 1U);
  EXPECT_NE(t.warnings[0].find("29 unnamed markers are kept as point_31 to point_59"), std::string::npos)
      << t.warnings[0];
  EXPECT_EQ(t.valid, original->points.valid);
  for (std::size_t i = 0; i < t.positions_mm.size(); ++i) {
    ASSERT_EQ(t.positions_mm[i], original->points.positions_mm[i]) << "sample " << i;
  }
}

TEST(Trc, MoreDataColumnsThanNumMarkersAndNames) {
  // NumMarkers 2 and two names, but three markers of data (the third partly empty).
  std::string s = k_small;
  const std::string row = "11\t0.017\t1.25\t2\t3\t4\t5\t6";
  s.replace(s.find(row), row.size(), row + "\t7\t8\t9");
  auto r = read_trc(s);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  const auto& t = r->points;
  EXPECT_EQ(t.labels, (std::vector<std::string>{"A", "B", "point_3"}));
  EXPECT_FALSE(t.is_valid(0, 2));
  ASSERT_TRUE(t.is_valid(1, 2));
  EXPECT_EQ(t.at(1, 2), (vec3{7000, 8000, 9000}));
  ASSERT_EQ(t.warnings.size(), 1U);
  EXPECT_NE(t.warnings[0].find("kept as point_3"), std::string::npos) << t.warnings[0];
}

TEST(Trc, BareRowsUnderAWideHeaderAreRefused) {
  // 2000 names over 200 rows that hold only a frame number: 400 000 samples from ~6 KB.
  std::string s = "PathFileType\t4\nDataRate\tNumMarkers\n100\t2000\nFrame#\tTime";
  for (int m = 0; m < 2000; ++m) s += "\tm" + std::to_string(m) + "\t\t";
  s += "\n\n";
  for (int f = 1; f <= 200; ++f) s += std::to_string(f) + "\n";
  auto r = read_trc(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.err().message.find("more samples than"), std::string::npos) << r.err().describe();
}

TEST(Trc, BrokenInputIsAnError) {
  EXPECT_FALSE(read_trc("").ok());
  EXPECT_FALSE(read_trc("hello\nworld\n").ok());
  EXPECT_FALSE(read_trc("PathFileType\t4\n").ok());
  std::string s = k_small;
  s += "oops\t1\t2\t3\n";
  auto r = read_trc(s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.err().offset, std::string(k_small).size());
  // Every prefix: an error or a trajectory, never a crash.
  for (std::size_t n = 0; n < std::string(k_small).size(); ++n) {
    auto p = read_trc(std::string_view(k_small, n));
    if (p.ok()) {
      EXPECT_EQ(p->points.valid.size(), p->points.frames * p->points.marker_count());
    }
  }
}

// TRC's one Units field cannot say that a column is in degrees: model outputs are refused.
TEST(Trc, WriterRefusesModelOutputs) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto c = knotstream::formats::read_c3d(
      knotstream::test::read_bytes(knotstream::test::corpus_file("pyCGM2_CGM24_Walking01.c3d")));
  ASSERT_TRUE(c.ok());
  auto text = write_trc(c->points);
  ASSERT_FALSE(text.ok());
  EXPECT_NE(text.err().message.find("63 of the 171 channels are model outputs"), std::string::npos)
      << text.err().describe();
  EXPECT_TRUE(write_trc(markers_of(c->points)).ok());
}

TEST(Trc, WriterRejectsTabsInLabels) {
  trajectory t;
  t.labels = {"a\tb"};
  t.resize(1);
  EXPECT_FALSE(write_trc(t).ok());
}

}  // namespace
