// Broken and hostile C3D input: every case returns an error that names the problem and its byte
// offset, or reads past a recoverable inconsistency with a warning; nothing crashes (the ASan
// build runs these too).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "knotstream/formats/c3d.hpp"

namespace {

using knotstream::trajectory;
using knotstream::vec3;
using knotstream::formats::c3d_file;
using knotstream::formats::read_c3d;
using knotstream::formats::write_c3d;
using bytes_t = std::vector<std::uint8_t>;

// A small, valid Intel float file written by our writer: 20 frames x 3 markers, block 2 params.
bytes_t sample() {
  trajectory t;
  t.rate_hz = 100;
  t.labels = {"A", "B", "C"};
  t.resize(20);
  for (std::size_t i = 0; i < t.valid.size(); ++i) {
    t.positions_mm[i] = vec3{double(i) + 1, 2, 3};
    t.valid[i] = 1;
  }
  return write_c3d(t).value();
}

const knotstream::formats::c3d_parameter& param(const bytes_t& b, const char* g, const char* n) {
  static c3d_file f;
  f = read_c3d(b).value();
  const auto* p = f.info.parameter(g, n);
  EXPECT_NE(p, nullptr) << g << ":" << n;
  return *p;
}

// Byte offset of the first data element of a scalar/array parameter record (names < 128).
std::size_t data_offset(const bytes_t& b, const char* g, const char* n) {
  const auto& p = param(b, g, n);
  return p.offset + 2 + p.name.size() + 2 + 2 + p.dims.size();
}

void put16(bytes_t& b, std::size_t at, std::uint16_t v) {
  b[at] = std::uint8_t(v);
  b[at + 1] = std::uint8_t(v >> 8);
}

std::string expect_error(const bytes_t& b, const std::string& needle) {
  auto r = read_c3d(b);
  EXPECT_FALSE(r.ok()) << "expected an error mentioning '" << needle << "'";
  if (r.ok()) return {};
  EXPECT_NE(r.err().message.find(needle), std::string::npos) << r.err().describe();
  EXPECT_NE(r.err().offset, knotstream::error::k_no_offset) << r.err().describe();
  EXPECT_LE(r.err().offset, b.size()) << r.err().describe();
  return r.err().describe();
}

// Reads, with a warning that mentions `needle` (a tolerant path, not an error).
c3d_file expect_warning(const bytes_t& b, const std::string& needle) {
  auto r = read_c3d(b);
  EXPECT_TRUE(r.ok()) << "expected a warning mentioning '" << needle << "': " << r.err().describe();
  if (!r.ok()) return {};
  const auto& w = r->points.warnings;
  EXPECT_TRUE(std::any_of(w.begin(), w.end(),
                          [&](const std::string& s) { return s.find(needle) != std::string::npos; }))
      << "no warning mentions '" << needle << "'";
  return std::move(r.value());
}

TEST(C3dHostile, SampleIsValid) {
  auto r = read_c3d(sample());
  ASSERT_TRUE(r.ok()) << r.err().describe();
  EXPECT_EQ(r->points.frames, 20U);
}

TEST(C3dHostile, ZeroLengthInput) {
  auto r = read_c3d({});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.err().offset, 0U);
  EXPECT_NE(r.err().message.find("empty"), std::string::npos);
}

TEST(C3dHostile, TruncatedHeader) {
  auto b = sample();
  b.resize(100);
  expect_error(b, "truncated C3D header");
}

TEST(C3dHostile, NotAC3dFile) {
  auto b = sample();
  b[1] = 0x51;
  expect_error(b, "not a C3D file");
}

TEST(C3dHostile, ParameterSectionPastTheEnd) {
  auto b = sample();
  b[0] = 200;
  expect_error(b, "parameter section");
}

TEST(C3dHostile, UnknownProcessor) {
  auto b = sample();
  b[512 + 3] = 99;
  EXPECT_EQ(read_c3d(b).ok(), false);
  auto r = read_c3d(b);
  EXPECT_EQ(r.err().offset, 512U + 3);
}

TEST(C3dHostile, UnsetProcessorByteReadsAsIntel) {
  auto b = sample();
  b[512 + 3] = 0;
  const auto f = expect_warning(b, "processor type byte is 0");
  EXPECT_EQ(f.info.processor, knotstream::formats::c3d_processor::intel);
  const auto original = read_c3d(sample()).value();
  EXPECT_EQ(f.points.labels, original.points.labels);
  EXPECT_EQ(f.points.positions_mm, original.points.positions_mm);
}

TEST(C3dHostile, DataStartPastTheEnd) {
  auto b = sample();
  put16(b, 16, 60000);
  put16(b, data_offset(sample(), "POINT", "DATA_START"), 60000);
  expect_error(b, "data start block");
}

TEST(C3dHostile, DataStartZeroEverywhere) {
  auto b = sample();
  put16(b, 16, 0);
  put16(b, data_offset(sample(), "POINT", "DATA_START"), 0);
  expect_error(b, "data start block");
}

TEST(C3dHostile, DataStartZeroInParametersOnlyIsRecovered) {
  auto b = sample();
  put16(b, data_offset(sample(), "POINT", "DATA_START"), 0);
  auto r = read_c3d(b);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  EXPECT_EQ(r->points.frames, 20U);
  EXPECT_FALSE(r->points.warnings.empty());
}

TEST(C3dHostile, HugePointCount) {
  auto b = sample();
  put16(b, 2, 65535);
  put16(b, data_offset(sample(), "POINT", "USED"), 65535);
  expect_error(b, "no complete frame");
}

TEST(C3dHostile, HugeFrameCountIsClampedToTheData) {
  auto b = sample();
  put16(b, 8, 65535);  // header last frame
  auto r = read_c3d(b);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  // The last block's zero padding holds one more (all-zero, hence missing) frame.
  EXPECT_EQ(r->points.frames, r->info.frames_in_file);
  EXPECT_GE(r->points.frames, 20U);
  EXPECT_LT(r->points.frames, 65535U);
  EXPECT_FALSE(r->points.warnings.empty());
}

// A record that does not fit ends the parameter section: the records before it are kept, the
// points still read (here POINT:LABELS is lost, so the labels are generated).
TEST(C3dHostile, HugeParameterDimensionsEndTheParameterSection) {
  auto b = sample();
  const auto& p = param(b, "POINT", "LABELS");
  const std::size_t dims_at = p.offset + 2 + p.name.size() + 2 + 2;
  b[dims_at] = 255;
  b[dims_at + 1] = 255;
  const auto f = expect_warning(b, "declares more data");
  EXPECT_EQ(f.points.frames, 20U);
  EXPECT_EQ(f.points.labels, (std::vector<std::string>{"point_1", "point_2", "point_3"}));
  EXPECT_EQ(f.info.parameter("POINT", "LABELS"), nullptr);
  EXPECT_NE(f.info.parameter("POINT", "USED"), nullptr);
}

TEST(C3dHostile, NegativeDimensionCountAndType) {
  auto b = sample();
  const auto& p = param(b, "POINT", "LABELS");
  const std::size_t type_at = p.offset + 2 + p.name.size() + 2;
  auto c = b;
  c[type_at + 1] = 0xFF;  // -1 dimensions, read as 255 dimensions of whatever follows
  auto r = read_c3d(c);
  if (r.ok()) {
    // The chain survives (links are explicit), but the labels are lost, and that is reported.
    EXPECT_FALSE(r->points.warnings.empty());
  } else {
    EXPECT_FALSE(r.err().message.empty());
  }
  c = b;
  c[type_at] = 3;  // not a C3D element type
  const auto f = expect_warning(c, "unknown element type");
  EXPECT_EQ(f.points.frames, 20U);
  ASSERT_FALSE(f.points.labels.empty());
  EXPECT_EQ(f.points.labels[0], "point_1");
}

TEST(C3dHostile, NegativeFrameRange) {
  auto b = sample();
  put16(b, 6, 500);  // first frame after last (20)
  // Make TRIAL and POINT:FRAMES unusable too, so nothing can rescue the count.
  put16(b, data_offset(sample(), "TRIAL", "ACTUAL_START_FIELD"), 10);
  put16(b, data_offset(sample(), "TRIAL", "ACTUAL_END_FIELD"), 5);
  auto c = b;
  // Remove POINT:FRAMES by renaming it.
  const auto& p = param(sample(), "POINT", "FRAMES");
  c[p.offset + 2] = 'X';
  expect_error(c, "before first frame");
}

TEST(C3dHostile, EndlessParameterChain) {
  auto b = sample();
  // The last record links with 0; make it link back to the first record.
  const auto f = read_c3d(b).value();
  const auto& last = f.info.groups.back().parameters.back();
  const std::size_t link_at = last.offset + 2 + last.name.size();
  const auto back = std::int16_t(-(std::int64_t(link_at) - 516));
  put16(b, link_at, std::uint16_t(back));
  // The backward link ends the chain; that last record itself is whole and kept.
  const auto g = expect_warning(b, "links backwards");
  ASSERT_EQ(g.info.groups.size(), f.info.groups.size());
  EXPECT_EQ(g.info.groups.back().parameters.size(), f.info.groups.back().parameters.size());
  EXPECT_EQ(g.points.labels, f.points.labels);
}

TEST(C3dHostile, ParameterChainRunningOffTheSection) {
  auto b = sample();
  const auto f = read_c3d(b).value();
  const auto& last = f.info.groups.back().parameters.back();
  const std::size_t link_at = last.offset + 2 + last.name.size();
  // Link to the last 3 bytes before the data: a record whose name cannot fit.
  const std::size_t data_at = (f.info.data_start_block - 1) * 512;
  put16(b, link_at, std::uint16_t(data_at - 3 - link_at));
  b[data_at - 3] = 50;  // name length 50
  b[data_at - 2] = 1;
  const auto g = expect_warning(b, "runs past the end of the parameter section");
  EXPECT_EQ(g.points.labels, f.points.labels);
  EXPECT_EQ(g.points.frames, 20U);
}

// Without a POINT group the header alone gives point count, scale, rate, frames and data start.
TEST(C3dHostile, NoPointGroupFallsBackToTheHeader) {
  auto b = sample();
  const auto f = read_c3d(b).value();
  const std::size_t at = 516;  // first record: the POINT group
  ASSERT_EQ(f.info.groups.front().name, "POINT");
  b[at + 2] = 'Q';
  const auto g = expect_warning(b, "no POINT group");
  EXPECT_EQ(g.points.labels, (std::vector<std::string>{"point_1", "point_2", "point_3"}));
  EXPECT_EQ(g.points.frames, f.points.frames);
  EXPECT_EQ(g.points.rate_hz, f.points.rate_hz);
  EXPECT_EQ(g.points.positions_mm, f.points.positions_mm);
  EXPECT_EQ(g.points.valid, f.points.valid);
}

TEST(C3dHostile, EmptyParameterSectionWithoutPointsIsAnEmptyRecording) {
  // Header and an all-zero parameter block: no points, no analog, no data start (the layout of
  // c3dio's examples/simple.c3d).
  bytes_t b(1024, 0);
  b[0] = 2;
  b[1] = 0x50;
  b[512 + 2] = 1;
  const auto f = expect_warning(b, "processor type byte is 0");
  EXPECT_EQ(f.points.marker_count(), 0U);
  EXPECT_TRUE(f.points.positions_mm.empty());
}

TEST(C3dHostile, EveryTruncationIsHandled) {
  const auto full = sample();
  const auto f = read_c3d(full).value();
  const std::size_t data_at = (f.info.data_start_block - 1) * 512;
  for (std::size_t n = 0; n < full.size(); ++n) {
    const bytes_t b(full.begin(), full.begin() + std::ptrdiff_t(n));
    auto r = read_c3d(b);
    if (n < data_at + f.info.frame_bytes) {
      ASSERT_FALSE(r.ok()) << n;
      EXPECT_FALSE(r.err().message.empty());
    } else {
      ASSERT_TRUE(r.ok()) << n << ": " << r.err().describe();
      EXPECT_EQ(r->points.frames, std::min<std::size_t>(20, (n - data_at) / f.info.frame_bytes));
      EXPECT_EQ(r->points.warnings.empty(), r->points.frames == 20U) << n;
    }
  }
}

TEST(C3dHostile, EveryByteOfHeaderAndParametersMutated) {
  const auto full = sample();
  const auto f = read_c3d(full).value();
  const std::size_t data_at = (f.info.data_start_block - 1) * 512;
  std::size_t errors = 0;
  for (std::size_t i = 0; i < data_at; ++i) {
    for (std::uint8_t v : {0x00, 0x01, 0x7F, 0x80, 0xFF}) {
      auto b = full;
      b[i] = v;
      auto r = read_c3d(b);
      if (!r.ok()) {
        ++errors;
        ASSERT_FALSE(r.err().message.empty());
        continue;
      }
      const auto& t = r->points;
      ASSERT_EQ(t.positions_mm.size(), t.frames * t.marker_count());
      ASSERT_EQ(t.valid.size(), t.frames * t.marker_count());
      ASSERT_LE(t.frames * t.marker_count() * 8, b.size());
    }
  }
  EXPECT_GT(errors, 0U);
}

}  // namespace
