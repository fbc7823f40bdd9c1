// The c3d.org sample suite (../shared/data/c3d-org, 95 files: the C3D community's conformance
// files, see its MANIFEST.md). Every file reads, with the frame and point counts its header
// states (decoded here independently of the reader), and with no warning but those listed below
// for a stated reason. Files byte-identical to a file of the mocap corpus also match that file's
// ezc3d reference values.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using knotstream::trajectory;
using knotstream::formats::c3d_file;
using knotstream::formats::read_c3d;
using bytes_t = std::vector<std::uint8_t>;

// The warnings each file is expected to give, and why (every other file reads without one).
// Each needle must match a warning and each warning a needle.
const std::map<std::string, std::vector<std::string>> k_expected_warnings = {
    // processor byte 0 and nothing else: an empty recording
    {"examples__simple.c3d",
     {"processor type byte is 0", "no POINT group", "no usable frame rate", "first frame number is 0",
      "no POINT:UNITS"}},
    // the writers left out POINT:UNITS
    {"sample_00__Cometa_Systems__EMG_Data_Cometa.c3d", {"no POINT:UNITS"}},
    {"sample_16__basketball.c3d", {"no POINT:UNITS"}},
    {"sample_16__giant.c3d", {"no POINT:UNITS"}},
    {"sample_16__golf.c3d", {"no POINT:UNITS"}},
    {"sample_28__dynamic.C3D", {"no POINT:UNITS", "no usable ANALOG:RATE"}},
    {"sample_28__standing.C3D", {"no POINT:UNITS", "no usable ANALOG:RATE"}},
    // ... and ANALOG:RATE (the analog runs at the frame rate, one sample per frame)
    {"sample_28__type1.C3D", {"no usable ANALOG:RATE"}},
    // fewer ANALOG:LABELS than ANALOG:USED channels (the rest are named analog_<n>)
    {"sample_00__Innovative_Sports_Training__Gait_with_EMG.c3d", {"12 of 32 analog channels have no label"}},
    {"sample_00__Innovative_Sports_Training__Static_Pose.c3d", {"12 of 32 analog channels have no label"}},
    {"sample_06__MACsample.c3d", {"10 of 16 analog channels have no label"}},
    {"sample_35__Mega_Electronics_Isokinetic_EMG_Angle_Torque_Sample_File.c3d", {"no POINT:UNITS"}},
    // PhoeniX: POINT:FRAMES one higher than the header, POINT:DATA_START unusable
    {"sample_13__Dance.c3d", {"POINT:FRAMES is 500", "POINT:DATA_START is 0"}},
    {"sample_13__Dance1.c3d", {"POINT:FRAMES is 499", "POINT:DATA_START is 1"}},
    {"sample_13__golfswing.c3d", {"POINT:FRAMES is 515", "POINT:DATA_START is 0"}},
    {"tests__data__short-copy.c3d", {"POINT:DATA_START is 14"}},
    // the file meant for tolerant readers: its EVENT group runs into the data section
    {"sample_18__bad_parameter_section.c3d", {"parameter record at byte 5564"}},
    // an empty parameter section: the header alone
    {"sample_20__phasespace_sample.c3d",
     {"no POINT group", "40 of 40 points have no label", "no POINT:UNITS"}},
    {"sample_24__MotionMonitorC3D.c3d",
     {"1 of 8 points have no label", "8 of 16 analog channels have no label"}},
    // POINT:USED 12 against the header's 11 (and 11 labels): only 11 fit the declared frames
    {"sample_27__kyowadengyo.c3d", {"POINT:USED is 12 but header word 2 says 11; using the header"}},
    {"sample_30__emgwl.c3d", {"first frame number is 0"}},
    // a group 7 whose group record is missing
    {"sample_10__TYPE-2.C3D", {"belongs to undefined group 7"}},
    {"sample_10__TYPE-4.C3D", {"belongs to undefined group 7"}},
};

// Header words (1-based, as the C3D documentation numbers them) in the file's byte order, read
// without the reader: the processor byte of the parameter section decides (86 big-endian).
struct header_words {
  bytes_t bytes;
  bool big_endian = false;
  [[nodiscard]] std::uint16_t word(std::size_t n) const {
    const std::uint8_t* p = bytes.data() + 2 * (n - 1);
    return big_endian ? std::uint16_t((p[0] << 8) | p[1]) : std::uint16_t(p[0] | (p[1] << 8));
  }
};

header_words header_of(const fs::path& path) {
  header_words h;
  h.bytes = knotstream::test::read_bytes(path);
  const std::size_t proc_at = (std::size_t(h.bytes.at(0)) - 1) * 512 + 3;
  h.big_endian = h.bytes.at(proc_at) == 86;
  return h;
}

bool has_warning(const trajectory& t, const std::string& needle) {
  return std::any_of(t.warnings.begin(), t.warnings.end(),
                     [&](const std::string& w) { return w.find(needle) != std::string::npos; });
}

// The MANIFEST's table rows: file name and byte count.
std::map<std::string, std::uintmax_t> manifest_sizes() {
  std::ifstream in(knotstream::test::c3d_org_dir() / "MANIFEST.md");
  std::map<std::string, std::uintmax_t> out;
  std::string line;
  while (std::getline(in, line)) {
    const bool c3d = line.find(".c3d") != std::string::npos || line.find(".C3D") != std::string::npos;
    if (line.rfind("| ", 0) != 0 || !c3d) continue;
    std::vector<std::string> cells;
    std::size_t at = 1;
    while (at < line.size()) {
      const std::size_t bar = line.find('|', at);
      if (bar == std::string::npos) break;
      std::string cell = line.substr(at, bar - at);
      cell.erase(0, cell.find_first_not_of(' '));
      cell.erase(cell.find_last_not_of(' ') + 1);
      cells.push_back(cell);
      at = bar + 1;
    }
    if (cells.size() >= 3) out[cells[0]] = std::stoull(cells[2]);
  }
  return out;
}

TEST(C3dOrgSuite, TheManifestListsEveryFileWithItsSize) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const auto listed = manifest_sizes();
  const auto files = knotstream::test::c3d_org_files();
  EXPECT_EQ(listed.size(), 95U);
  ASSERT_EQ(files.size(), listed.size());
  for (const auto& f : files) {
    const auto it = listed.find(f.filename().string());
    ASSERT_NE(it, listed.end()) << f << " is not in the MANIFEST";
    EXPECT_EQ(fs::file_size(f), it->second) << f;
  }
}

class C3dOrgFile : public testing::TestWithParam<fs::path> {};

TEST_P(C3dOrgFile, ReadsWithItsHeaderCountsAndOnlyTheExpectedWarnings) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const fs::path path = GetParam();
  const std::string name = path.filename().string();
  const header_words h = header_of(path);
  auto r = read_c3d(h.bytes);
  ASSERT_TRUE(r.ok()) << name << ": " << r.err().describe();
  const auto& t = r->points;

  // Points: header word 2, or POINT:USED where the reader says it used that instead.
  const std::size_t header_points = h.word(2);
  if (has_warning(t, "using POINT:USED")) {
    EXPECT_EQ(t.marker_count(), r->info.point_count);
  } else {
    EXPECT_EQ(t.marker_count(), header_points) << name;
  }
  // Frames: header words 4-5, unless the data section holds fewer (said in a warning).
  const std::size_t first = h.word(4), last = h.word(5);
  ASSERT_GE(last, first) << name;
  const std::size_t declared = last - first + 1;
  EXPECT_EQ(t.first_frame, std::int64_t(first)) << name;
  if (t.frames != declared) {
    EXPECT_LT(t.frames, declared) << name;
    EXPECT_TRUE(has_warning(t, "declares " + std::to_string(declared) + " frames")) << name;
  }
  EXPECT_EQ(t.positions_mm.size(), t.frames * t.marker_count());
  EXPECT_EQ(t.valid.size(), t.frames * t.marker_count());

  const auto it = k_expected_warnings.find(name);
  const std::vector<std::string> expected = it == k_expected_warnings.end() ? std::vector<std::string>{}
                                                                            : it->second;
  for (const auto& needle : expected) EXPECT_TRUE(has_warning(t, needle)) << name << ": " << needle;
  for (const auto& w : t.warnings) {
    EXPECT_TRUE(std::any_of(expected.begin(), expected.end(),
                            [&](const std::string& n) { return w.find(n) != std::string::npos; }))
        << name << ": unexpected warning: " << w;
  }
}

INSTANTIATE_TEST_SUITE_P(All, C3dOrgFile, testing::ValuesIn(knotstream::test::c3d_org_files()),
                         [](const testing::TestParamInfo<fs::path>& i) {
                           return knotstream::test::test_name(i.param);
                         });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(C3dOrgFile);

// c3d.org files byte-identical to a mocap corpus file match that file's ezc3d reference (where
// ezc3d could read it: not the MIPS Eb015s*, see the reference README).
TEST(C3dOrgSuite, FilesAlsoInTheCorpusMatchTheirEzc3dReference) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  KNOTSTREAM_REQUIRE_CORPUS();
  std::size_t compared = 0;
  for (const auto& path : knotstream::test::c3d_org_files()) {
    std::string base = path.filename().string();
    if (base.rfind("__") != std::string::npos) base = base.substr(base.rfind("__") + 2);
    const fs::path twin = knotstream::test::corpus_file(base);
    const fs::path ref = knotstream::test::corpus_dir() / "reference" / (base + ".json");
    const auto bytes = knotstream::test::read_bytes(path);
    if (!fs::exists(twin) || !fs::exists(ref) || knotstream::test::read_bytes(twin) != bytes) continue;
    std::ifstream in(ref);
    const auto j = nlohmann::json::parse(in);
    if (!j.at("usable_as_oracle").get<bool>()) continue;
    auto r = read_c3d(bytes);
    ASSERT_TRUE(r.ok()) << path << ": " << r.err().describe();
    EXPECT_EQ(r->points.frames, j.at("frames").get<std::size_t>()) << path;
    ASSERT_EQ(r->points.marker_count(), j.at("points").get<std::size_t>()) << path;
    const auto labels = j.at("labels").get<std::vector<std::string>>();
    for (std::size_t m = 0; m < r->points.marker_count(); ++m) {
      EXPECT_EQ(r->points.labels[m], labels.at(m)) << path;
    }
    ++compared;
  }
  // Walk1, Sample_Jump2, the Eb015 p/v files, Dance1, Capture0002, ... (the MANIFESTs' overlap).
  EXPECT_GE(compared, 10U);
  std::printf("compared %zu c3d.org files with the corpus reference\n", compared);
}

c3d_file read_suite_file(const std::string& name) {
  auto r = read_c3d(knotstream::test::read_bytes(knotstream::test::c3d_org_dir() / name));
  EXPECT_TRUE(r.ok()) << name << ": " << (r.ok() ? "" : r.err().describe());
  if (!r.ok()) return {};
  return std::move(r.value());
}

float little_endian_float(const bytes_t& b, std::size_t at) {
  float f = 0;
  std::memcpy(&f, b.data() + at, 4);  // the machine is little-endian, as the file
  return f;
}

TEST(C3dOrgSuite, PhasespaceEmptyParameterSectionReadsFromTheHeader) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const std::string name = "sample_20__phasespace_sample.c3d";
  const auto f = read_suite_file(name);
  const auto& t = f.points;
  ASSERT_EQ(t.marker_count(), 40U);
  ASSERT_EQ(t.frames, 701U);
  EXPECT_EQ(t.rate_hz, 30.0);
  EXPECT_EQ(t.labels.front(), "point_1");
  EXPECT_EQ(t.labels.back(), "point_40");
  // The samples are the header's float layout from block 3: (x, y, z, residual) per point.
  const auto bytes = knotstream::test::read_bytes(knotstream::test::c3d_org_dir() / name);
  for (std::size_t i : {std::size_t(0), std::size_t(39), std::size_t(700 * 40 + 17)}) {
    const std::size_t at = 1024 + 16 * i;
    if (little_endian_float(bytes, at + 12) < 0) {
      EXPECT_FALSE(t.valid[i]) << i;
      continue;
    }
    ASSERT_TRUE(t.valid[i]) << i;
    EXPECT_EQ(t.positions_mm[i].x, double(little_endian_float(bytes, at))) << i;
    EXPECT_EQ(t.positions_mm[i].z, double(little_endian_float(bytes, at + 8))) << i;
  }
  EXPECT_GT(f.info.missing.residual_negative, 0U);
}

TEST(C3dOrgSuite, BadParameterSectionKeepsTheRecordsBeforeTheBadOne) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const auto f = read_suite_file("sample_18__bad_parameter_section.c3d");
  EXPECT_EQ(f.points.marker_count(), 45U);
  EXPECT_EQ(f.points.frames, 332U);
  EXPECT_EQ(f.points.rate_hz, 120.0);
  // POINT:LABELS comes before the bad EVENT:LABELS record, so the labels are the file's own.
  for (const auto& l : f.points.labels) EXPECT_EQ(l.rfind("point_", 0), std::string::npos) << l;
  ASSERT_NE(f.info.group("EVENT"), nullptr);
  EXPECT_EQ(f.info.parameter("EVENT", "LABELS"), nullptr);
  EXPECT_NE(f.info.parameter("EVENT", "ICON_IDS"), nullptr);
}

TEST(C3dOrgSuite, ProcessorByteZeroIsAnEmptyIntelRecording) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const auto f = read_suite_file("examples__simple.c3d");
  EXPECT_EQ(f.info.processor, knotstream::formats::c3d_processor::intel);
  EXPECT_EQ(f.points.marker_count(), 0U);
}

TEST(C3dOrgSuite, KyowadengyoPointUsedOverTheHeaderIsOverruled) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const std::string name = "sample_27__kyowadengyo.c3d";
  const auto f = read_suite_file(name);
  ASSERT_EQ(f.points.marker_count(), 11U);
  EXPECT_EQ(f.points.frames, 152U);  // all declared frames, none clamped
  // int16 storage: frame 1, point 1, x is the word one frame (11 points + 24 analog values) in.
  const auto bytes = knotstream::test::read_bytes(knotstream::test::c3d_org_dir() / name);
  const std::size_t at = (std::size_t(f.info.data_start_block) - 1) * 512 + (4 * 11 + 24) * 2;
  std::int16_t word = 0;
  std::memcpy(&word, bytes.data() + at, 2);
  ASSERT_TRUE(f.points.is_valid(1, 0));
  EXPECT_EQ(f.points.at(1, 0).x, double(float(f.info.point_scale)) * word);
}

TEST(C3dOrgSuite, AnalogOnlyFilesReadAsNoPoints) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  for (const char* name : {"sample_00__Cometa_Systems__EMG_Data_Cometa.c3d", "sample_30__emgwl.c3d",
                           "sample_35__Mega_Electronics_Isokinetic_EMG_Angle_Torque_Sample_File.c3d"}) {
    const auto f = read_suite_file(name);
    EXPECT_EQ(f.points.marker_count(), 0U) << name;
    EXPECT_GT(f.info.analog_channels, 0U) << name;
    EXPECT_GT(f.points.frames, 0U) << name;
  }
}

}  // namespace
