// read_c3d -> write_c3d -> read_c3d keeps the whole trial (#18): every analog number bit for bit
// with its labels, scale, offset and rate; every parameter group the writer does not compute
// (FORCE_PLATFORM, EVENT, SUBJECTS, ...) with the same type, dimensions and data; model outputs
// with their kinds, units and values. Every C3D of the corpus and of the c3d.org suite.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/trial_check.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using knotstream::trajectory;
using knotstream::formats::c3d_file;
using knotstream::formats::c3d_group;
using knotstream::formats::c3d_parameter;
using knotstream::formats::c3d_storage;
using knotstream::formats::c3d_write_options;
using knotstream::formats::read_c3d;
using knotstream::formats::write_c3d;

std::string upper(std::string s) {
  for (auto& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// `name` is `base` or `base` followed by digits.
bool numbered(const std::string& name, const std::string& base) {
  if (name.rfind(base, 0) != 0) return false;
  return std::all_of(name.begin() + std::ptrdiff_t(base.size()), name.end(),
                     [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
}

// The parameters the writer states from the trajectory (docs/formats.md), upper case.
bool computed(const std::string& group, const std::string& name) {
  if (group == "POINT") {
    for (const char* n : {"USED", "FRAMES", "DATA_START", "SCALE", "RATE", "UNITS", "ANGLES",
                          "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS", "ANGLE_UNITS",
                          "FORCE_UNITS", "MOMENT_UNITS", "POWER_UNITS", "SCALAR_UNITS"}) {
      if (name == n) return true;
    }
    return numbered(name, "LABELS") || numbered(name, "DESCRIPTIONS");
  }
  if (group == "ANALOG") {
    for (const char* n : {"USED", "RATE", "GEN_SCALE", "FORMAT"}) {
      if (name == n) return true;
    }
    for (const char* b : {"LABELS", "DESCRIPTIONS", "UNITS", "SCALE", "OFFSET"}) {
      if (numbered(name, b)) return true;
    }
    return false;
  }
  return group == "TRIAL" && (name == "ACTUAL_START_FIELD" || name == "ACTUAL_END_FIELD");
}

bool same_numbers(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i] && !(std::isnan(a[i]) && std::isnan(b[i]))) return false;
  }
  return true;
}

// Every parameter of `before` that the writer keeps is in `after` as it was.
std::size_t expect_kept_parameters(const c3d_file& before, const c3d_file& after,
                                   const std::string& what) {
  std::size_t checked = 0;
  for (const c3d_group& g : before.info.groups) {
    for (const c3d_parameter& p : g.parameters) {
      if (computed(upper(g.name), upper(p.name))) continue;
      // The first of a name is the one kept (a group stored twice is merged, first wins).
      if (before.info.parameter(g.name, p.name) != &p) continue;
      const auto* q = after.info.parameter(g.name, p.name);
      if (q == nullptr) {
        ADD_FAILURE() << what << ": " << g.name << ":" << p.name << " lost";
        continue;
      }
      EXPECT_EQ(int(q->type), int(p.type)) << what << " " << g.name << ":" << p.name;
      EXPECT_EQ(q->dims, p.dims) << what << " " << g.name << ":" << p.name;
      EXPECT_TRUE(same_numbers(q->numbers, p.numbers)) << what << " " << g.name << ":" << p.name;
      EXPECT_EQ(q->characters, p.characters) << what << " " << g.name << ":" << p.name;
      EXPECT_EQ(q->description, p.description) << what << " " << g.name << ":" << p.name;
      ++checked;
    }
  }
  return checked;
}

void expect_same_analog(const trajectory& a, const trajectory& b, const std::string& what) {
  knotstream::test::expect_same_analog(a.analog, b.analog, what);
}

c3d_file reread(const trajectory& t, const c3d_write_options& options, const std::string& what) {
  auto bytes = write_c3d(t, options);
  EXPECT_TRUE(bytes.ok()) << what << ": " << (bytes.ok() ? "" : bytes.err().describe());
  if (!bytes.ok()) return {};
  auto r = read_c3d(*bytes);
  EXPECT_TRUE(r.ok()) << what << ": " << (r.ok() ? "" : r.err().describe());
  if (!r.ok()) return {};
  return std::move(r.value());
}

std::vector<fs::path> every_c3d() {
  auto files = knotstream::test::corpus_files(".c3d");
  for (const auto& f : knotstream::test::c3d_org_files()) files.push_back(f);
  return files;
}

TEST(C3dTrialRoundTrip, EveryFileKeepsItsAnalogParametersAndModelOutputs) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  std::size_t with_analog = 0, with_force_plates = 0, parameters = 0;
  for (const auto& path : every_c3d()) {
    const std::string what = path.filename().string();
    auto r = read_c3d(knotstream::test::read_bytes(path));
    ASSERT_TRUE(r.ok()) << what;
    const c3d_file& before = *r;
    const c3d_file after = reread(before.points, {}, what);
    const trajectory& a = before.points;
    const trajectory& b = after.points;
    ASSERT_EQ(b.labels, a.labels) << what;
    EXPECT_EQ(b.kinds, a.kinds) << what;
    EXPECT_EQ(b.units, a.units) << what;
    ASSERT_EQ(b.valid, a.valid) << what;
    for (std::size_t i = 0; i < a.positions_mm.size(); ++i) {
      if (!a.valid[i]) continue;
      // Written as float32 in the file's units (int16 sources round once).
      const auto p = a.positions_mm[i], q = b.positions_mm[i];
      for (auto [u, v] : {std::pair{p.x, q.x}, std::pair{p.y, q.y}, std::pair{p.z, q.z}}) {
        ASSERT_LE(std::abs(u - v), 1e-6 * std::max(1.0, std::abs(u))) << what << " sample " << i;
      }
    }
    expect_same_analog(a, b, what);
    parameters += expect_kept_parameters(before, after, what);
    with_analog += a.analog.channel_count() > 0 ? 1 : 0;
    if (before.info.group("FORCE_PLATFORM") != nullptr) {
      ASSERT_NE(after.info.group("FORCE_PLATFORM"), nullptr) << what;
      ++with_force_plates;
    }
  }
  EXPECT_GE(with_analog, 95U);
  EXPECT_GE(with_force_plates, 100U);
  EXPECT_GT(parameters, 3000U);
}

// int16 storage keeps the int16 analog words (signed and unsigned) as they were.
TEST(C3dTrialRoundTrip, Int16StorageKeepsInt16AnalogWords) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  std::size_t files = 0;
  for (const auto& path : every_c3d()) {
    const std::string what = path.filename().string();
    auto r = read_c3d(knotstream::test::read_bytes(path));
    ASSERT_TRUE(r.ok()) << what;
    if (r->info.storage != c3d_storage::int16 || r->points.analog.channel_count() == 0) continue;
    c3d_write_options options;
    options.storage = c3d_storage::int16;
    options.int16_scale = r->info.point_scale;
    const c3d_file after = reread(r->points, options, what);
    EXPECT_EQ(after.info.storage, c3d_storage::int16) << what;
    expect_same_analog(r->points, after.points, what);
    expect_kept_parameters(*r, after, what);
    ++files;
  }
  EXPECT_GE(files, 25U);
}

TEST(C3dTrialRoundTrip, Int16StorageRefusesAFractionalAnalogNumber) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto r = read_c3d(knotstream::test::read_bytes(knotstream::test::corpus_file("Capture0002.c3d")));
  ASSERT_TRUE(r.ok());
  ASSERT_GT(r->points.analog.stored.size(), 0U);
  r->points.analog.stored[0] = 0.5F;
  c3d_write_options options;
  options.storage = c3d_storage::int16;
  auto w = write_c3d(r->points, options);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.err().message.find("int16 storage cannot hold it"), std::string::npos)
      << w.err().describe();
  options.storage = c3d_storage::float32;
  EXPECT_TRUE(write_c3d(r->points, options).ok());
}

// Without a kept section the analog channels are written all the same, and nothing else is made up.
TEST(C3dTrialRoundTrip, AnalogWithoutAParameterSection) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto r = read_c3d(knotstream::test::read_bytes(knotstream::test::corpus_file("Capture0002.c3d")));
  ASSERT_TRUE(r.ok());
  ASSERT_NE(r->info.group("FORCE_PLATFORM"), nullptr);
  trajectory t = r->points;
  t.parameters = {};
  const c3d_file after = reread(t, {}, "Capture0002 without parameters");
  expect_same_analog(t, after.points, "Capture0002 without parameters");
  EXPECT_EQ(after.info.group("FORCE_PLATFORM"), nullptr);
  EXPECT_NE(after.info.parameter("MANUFACTURER", "COMPANY"), nullptr);
}

// Model outputs are written in their own unit: a file in metres keeps its angles in degrees.
TEST(C3dTrialRoundTrip, ModelOutputsKeepTheirUnitInAFileOfMetres) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto r = read_c3d(knotstream::test::read_bytes(knotstream::test::corpus_file("RCH.08.c3d")));
  ASSERT_TRUE(r.ok());
  trajectory t = r->points;
  t.original_units = "m";
  const c3d_file after = reread(t, {}, "RCH.08 in metres");
  const trajectory& b = after.points;
  ASSERT_EQ(b.original_units, "m");
  ASSERT_EQ(b.kinds, t.kinds);
  ASSERT_EQ(b.units, t.units);
  ASSERT_EQ(b.valid, t.valid);
  const auto* angles = after.info.parameter("POINT", "ANGLES");
  ASSERT_NE(angles, nullptr);
  EXPECT_NE(std::find(angles->strings.begin(), angles->strings.end(), "LHipAngles"),
            angles->strings.end());
  EXPECT_EQ(after.info.parameter("POINT", "ANGLE_UNITS")->strings.at(0), "deg");
  for (std::size_t i = 0; i < t.positions_mm.size(); ++i) {
    if (!t.valid[i]) continue;
    const std::size_t c = i % t.marker_count();
    if (knotstream::is_model_output(t.kind(c))) {
      ASSERT_EQ(b.positions_mm[i], t.positions_mm[i]) << t.labels[c];  // written as stored
    } else {
      // mm -> m -> mm through float32: within a float32 step of the metre value.
      ASSERT_NEAR(b.positions_mm[i].x, t.positions_mm[i].x, 1e-3) << t.labels[c];
    }
  }
}

}  // namespace
