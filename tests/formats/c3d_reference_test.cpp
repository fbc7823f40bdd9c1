// Every C3D of the corpus against the values the ezc3d library read from it
// (../shared/data/mocap/reference/<file>.c3d.json), with the tolerances of that folder's README.
// The reference is in the file's own units; we compare our millimetres divided by the unit factor
// the test derives from the JSON's "units".
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

using knotstream::formats::c3d_storage;
using knotstream::formats::read_c3d;
using nlohmann::json;

std::filesystem::path reference_path(const std::string& file) {
  return knotstream::test::corpus_dir() / "reference" / (file + ".json");
}

json load_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << "missing reference " << p;
  return json::parse(in);
}

double unit_factor(const std::string& units) {
  if (units == "mm") return 1.0;
  if (units == "m") return 1000.0;
  if (units == "cm") return 10.0;
  ADD_FAILURE() << "unexpected reference units " << units;
  return 1.0;
}

// |ours - ref| <= 1e-6 max(1, |ref|): the README's tolerance for coordinates.
void expect_coordinate(double ours, double ref, const std::string& what) {
  EXPECT_LE(std::abs(ours - ref), 1e-6 * std::max(1.0, std::abs(ref))) << what;
}
void expect_sum(double ours, double ref, const std::string& what) {
  EXPECT_LE(std::abs(ours - ref), 1e-9 * std::max(1.0, std::abs(ref))) << what;
}

class C3dReference : public testing::TestWithParam<std::filesystem::path> {};

TEST_P(C3dReference, MatchesEzc3d) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto path = GetParam();
  const std::string name = path.filename().string();
  json own = load_json(reference_path(name));
  json ref = own;
  if (!own.at("usable_as_oracle").get<bool>()) {
    // ezc3d refuses MIPS; the README says the Intel twin's values are the reference.
    ASSERT_EQ(name.rfind("Eb015s", 0), 0U) << name << " has no usable reference and no twin";
    ref = load_json(reference_path("Eb015p" + name.substr(6)));
  }

  const auto bytes = knotstream::test::read_bytes(path);
  auto r = read_c3d(bytes);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  const auto& t = r->points;
  const auto& info = r->info;

  // Header and parameter facts stated in the file's own JSON.
  EXPECT_EQ(int(info.processor), own.at("processor_byte").get<int>());
  EXPECT_EQ(info.header_first_frame, own.at("header_raw_first_frame").get<int>());
  EXPECT_EQ(info.header_last_frame, own.at("header_raw_last_frame").get<int>());
  EXPECT_EQ(info.point_count, own.at("header_raw_points").get<std::size_t>());

  const auto points = ref.at("points").get<std::size_t>();
  ASSERT_EQ(t.marker_count(), points);
  ASSERT_EQ(t.frames, ref.at("frames").get<std::size_t>());
  EXPECT_EQ(t.first_frame, own.at("header_raw_first_frame").get<std::int64_t>());
  EXPECT_NEAR(t.rate_hz, ref.at("frame_rate").get<double>(), 1e-6 * ref.at("frame_rate").get<double>());
  EXPECT_EQ(info.storage == c3d_storage::float32 ? "float" : "int16", ref.at("storage").get<std::string>());
  if (own.contains("point_scale_param")) {
    EXPECT_EQ(info.point_scale, own.at("point_scale_param").get<double>());
  }
  const auto units = ref.at("units").get<std::string>();
  EXPECT_EQ(t.original_units, units);
  const double factor = unit_factor(units);

  const auto& labels = ref.at("labels");
  ASSERT_GE(labels.size(), points);
  for (std::size_t m = 0; m < points; ++m) EXPECT_EQ(t.labels[m], labels[m].get<std::string>()) << m;

  EXPECT_EQ(info.missing.residual_negative, ref.at("missing_by").at("residual_negative").get<std::size_t>());
  EXPECT_EQ(info.missing.nan_coordinate, ref.at("missing_by").at("nan_coord").get<std::size_t>());
  EXPECT_EQ(info.missing.all_zero, ref.at("missing_by").at("all_zero").get<std::size_t>());

  std::size_t valid_total = 0;
  double checksum = 0;
  std::vector<std::array<double, 3>> sums(points, {0, 0, 0});
  for (std::size_t f = 0; f < t.frames; ++f) {
    for (std::size_t m = 0; m < points; ++m) {
      if (!t.is_valid(f, m)) continue;
      const auto p = t.at(f, m);
      const double x = p.x / factor, y = p.y / factor, z = p.z / factor;
      sums[m][0] += x;
      sums[m][1] += y;
      sums[m][2] += z;
      checksum += x + 2 * y + 3 * z;
      ++valid_total;
    }
  }
  EXPECT_EQ(valid_total, ref.at("valid_samples").get<std::size_t>());
  expect_sum(checksum, ref.at("checksum").get<double>(), "checksum");

  for (std::size_t m = 0; m < points; ++m) {
    const auto& pp = ref.at("per_point")[m];
    const std::string who = name + " point " + std::to_string(m) + " " + t.labels[m];
    ASSERT_EQ(t.valid_count(m), pp.at("valid").get<std::size_t>()) << who;
    for (int a = 0; a < 3; ++a) {
      expect_sum(sums[m][std::size_t(a)], pp.at("sum")[std::size_t(a)].get<double>(), who + " sum");
    }
    for (const char* end : {"first", "last"}) {
      const auto& s = pp.at(end);
      if (s.is_null()) {
        EXPECT_EQ(t.valid_count(m), 0U) << who;
        continue;
      }
      const auto f = s[0].get<std::size_t>();
      ASSERT_LT(f, t.frames) << who;
      ASSERT_TRUE(t.is_valid(f, m)) << who << " " << end;
      // first/last valid index: nothing valid before/after it.
      if (std::string(end) == "first") {
        for (std::size_t g = 0; g < f; ++g) EXPECT_FALSE(t.is_valid(g, m)) << who;
      } else {
        for (std::size_t g = f + 1; g < t.frames; ++g) EXPECT_FALSE(t.is_valid(g, m)) << who;
      }
      const auto p = t.at(f, m);
      expect_coordinate(p.x / factor, s[1].get<double>(), who + " " + end + " x");
      expect_coordinate(p.y / factor, s[2].get<double>(), who + " " + end + " y");
      expect_coordinate(p.z / factor, s[3].get<double>(), who + " " + end + " z");
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Corpus, C3dReference,
                         testing::ValuesIn(knotstream::test::corpus_files(".c3d")),
                         [](const auto& info) { return knotstream::test::test_name(info.param); });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(C3dReference);

TEST(C3dReferenceCorpus, EveryC3dHasAReference) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto files = knotstream::test::corpus_files(".c3d");
  EXPECT_GE(files.size(), 27U);
  for (const auto& f : files) EXPECT_TRUE(std::filesystem::exists(reference_path(f.filename().string()))) << f;
}

}  // namespace
