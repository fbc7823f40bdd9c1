// What the C3D reader keeps beyond the marker positions (#18): model outputs with their kinds and
// units, every analog channel as stored, and the parameter section byte for byte. Real files of
// the corpus and of the c3d.org suite; the words are decoded here again, independently of the
// reader, from the layout the C3D documentation gives.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using knotstream::channel_kind;
using knotstream::trajectory;
using knotstream::formats::c3d_file;
using knotstream::formats::c3d_processor;
using knotstream::formats::c3d_storage;
using knotstream::formats::read_c3d;
using bytes_t = std::vector<std::uint8_t>;

c3d_file read_path(const fs::path& path, bytes_t* bytes_out = nullptr) {
  const auto bytes = knotstream::test::read_bytes(path);
  auto r = read_c3d(bytes);
  EXPECT_TRUE(r.ok()) << path << ": " << (r.ok() ? "" : r.err().describe());
  if (bytes_out != nullptr) *bytes_out = bytes;
  if (!r.ok()) return {};
  return std::move(r.value());
}

std::size_t label_index(const trajectory& t, const std::string& label) {
  for (std::size_t i = 0; i < t.labels.size(); ++i) {
    if (t.labels[i] == label) return i;
  }
  ADD_FAILURE() << "no label " << label;
  return 0;
}

// Every C3D file of the corpus and of the c3d.org suite.
std::vector<fs::path> every_c3d() {
  auto files = knotstream::test::corpus_files(".c3d");
  for (const auto& f : knotstream::test::c3d_org_files()) files.push_back(f);
  return files;
}

// ---- model outputs -----------------------------------------------------------------------------

TEST(C3dModelOutputs, RchHipAnglesAreAnglesInDegreesAsEzc3dReadsThem) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const auto f = read_path(knotstream::test::corpus_file("RCH.08.c3d"));
  const trajectory& t = f.points;
  ASSERT_EQ(t.kinds.size(), t.marker_count());
  ASSERT_EQ(t.units.size(), t.marker_count());
  std::size_t model_outputs = 0;
  for (std::size_t i = 0; i < t.marker_count(); ++i) {
    EXPECT_EQ(f.info.model_output[i] != 0, knotstream::is_model_output(t.kind(i))) << t.labels[i];
    if (t.kind(i) == channel_kind::marker) {
      EXPECT_EQ(t.unit(i), "mm") << t.labels[i];
    }
    model_outputs += f.info.model_output[i];
  }
  EXPECT_EQ(model_outputs, 157U);  // the MANIFEST: 154 markers + 157 model outputs
  const std::size_t hip = label_index(t, "LHipAngles");
  EXPECT_EQ(t.kind(hip), channel_kind::angle);
  EXPECT_EQ(t.unit(hip), "deg");
  EXPECT_EQ(t.kind(label_index(t, "LASI")), channel_kind::marker);
  EXPECT_EQ(t.kind(label_index(t, "LHipMoment")), channel_kind::moment);
  EXPECT_EQ(t.kind(label_index(t, "LHipPower")), channel_kind::power);

  // ezc3d's values (the file's own units: the angles are degrees, never scaled as lengths).
  std::ifstream in(knotstream::test::corpus_dir() / "reference" / "RCH.08.c3d.json");
  const auto ref = nlohmann::json::parse(in);
  const auto labels = ref.at("labels").get<std::vector<std::string>>();
  std::size_t checked = 0;
  for (std::size_t r = 0; r < labels.size(); ++r) {
    const std::size_t i = label_index(t, labels[r]);
    if (!knotstream::is_model_output(t.kind(i))) continue;
    const auto& pp = ref.at("per_point").at(r);
    ASSERT_EQ(t.valid_count(i), pp.at("valid").get<std::size_t>()) << labels[r];
    if (pp.at("first").is_null()) continue;
    for (const char* end : {"first", "last"}) {
      const auto s = pp.at(end).get<std::vector<double>>();
      const auto frame = std::size_t(s[0]);
      ASSERT_TRUE(t.is_valid(frame, i)) << labels[r];
      EXPECT_EQ(t.at(frame, i).x, s[1]) << labels[r] << " " << end;
      EXPECT_EQ(t.at(frame, i).y, s[2]) << labels[r] << " " << end;
      EXPECT_EQ(t.at(frame, i).z, s[3]) << labels[r] << " " << end;
    }
    const auto sum = pp.at("sum").get<std::vector<double>>();
    double sx = 0, sy = 0, sz = 0;
    for (std::size_t fr = 0; fr < t.frames; ++fr) {
      if (!t.is_valid(fr, i)) continue;
      sx += t.at(fr, i).x;
      sy += t.at(fr, i).y;
      sz += t.at(fr, i).z;
    }
    EXPECT_NEAR(sx, sum[0], 1e-9 * std::max(1.0, std::abs(sum[0]))) << labels[r];
    EXPECT_NEAR(sy, sum[1], 1e-9 * std::max(1.0, std::abs(sum[1]))) << labels[r];
    EXPECT_NEAR(sz, sum[2], 1e-9 * std::max(1.0, std::abs(sum[2]))) << labels[r];
    ++checked;
  }
  EXPECT_GT(checked, 100U);
}

// Each model output's unit is its POINT:<KIND>_UNITS: Vicon's files state them.
TEST(C3dModelOutputs, UnitsComeFromThePointUnitsParameters) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const std::map<channel_kind, std::string> unit_parameter = {
      {channel_kind::angle, "ANGLE_UNITS"}, {channel_kind::force, "FORCE_UNITS"},
      {channel_kind::moment, "MOMENT_UNITS"}, {channel_kind::power, "POWER_UNITS"}};
  std::size_t files = 0;
  for (const char* name : {"RCH.08.c3d", "S4-AMGait03.c3d", "pyCGM2_CGM24_Walking01.c3d", "sub_labels.c3d"}) {
    const auto f = read_path(knotstream::test::corpus_file(name));
    const trajectory& t = f.points;
    std::set<channel_kind> seen;
    for (std::size_t i = 0; i < t.marker_count(); ++i) {
      const auto it = unit_parameter.find(t.kind(i));
      if (it == unit_parameter.end()) continue;
      const auto* p = f.info.parameter("POINT", it->second);
      ASSERT_NE(p, nullptr) << name << " " << it->second;
      EXPECT_EQ(t.unit(i), p->strings.at(0)) << name << " " << t.labels[i];
      seen.insert(t.kind(i));
    }
    EXPECT_GE(seen.size(), 3U) << name;  // angles, forces, moments (and powers)
    ++files;
  }
  EXPECT_EQ(files, 4U);
}

// POINT:UNITS scales the markers only: with "m" the markers grow 1000 times, the angles do not.
TEST(C3dModelOutputs, AreNotScaledByPointUnits) {
  KNOTSTREAM_REQUIRE_CORPUS();
  bytes_t bytes;
  const auto mm = read_path(knotstream::test::corpus_file("RCH.08.c3d"), &bytes);
  const auto* units = mm.info.parameter("POINT", "UNITS");
  ASSERT_NE(units, nullptr);
  ASSERT_EQ(units->strings.at(0), "mm");
  // The record: name length, group id, name, link (2), type, dimension count, dimensions, data.
  const std::size_t data_at = units->offset + 2 + bytes[units->offset] + 2 + 2 + units->dims.size();
  ASSERT_EQ(std::memcmp(bytes.data() + data_at, "mm", 2), 0);
  bytes[data_at + 1] = ' ';  // "m "
  auto m = read_c3d(bytes);
  ASSERT_TRUE(m.ok()) << m.err().describe();
  ASSERT_EQ(m->points.original_units, "m");
  const trajectory& a = mm.points;
  const trajectory& b = m->points;
  ASSERT_EQ(a.valid, b.valid);
  for (std::size_t i = 0; i < a.marker_count(); ++i) {
    const double k = knotstream::is_model_output(a.kind(i)) ? 1.0 : 1000.0;
    for (std::size_t fr = 0; fr < a.frames; fr += 37) {
      if (!a.is_valid(fr, i)) continue;
      ASSERT_EQ(b.at(fr, i).x, a.at(fr, i).x * k) << a.labels[i];
      ASSERT_EQ(b.at(fr, i).z, a.at(fr, i).z * k) << a.labels[i];
    }
  }
}

TEST(C3dModelOutputs, FilesWithoutModelOutputsLeaveKindsEmpty) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const auto& path : knotstream::test::corpus_files(".c3d")) {
    const auto f = read_path(path);
    bool any = false;
    for (auto m : f.info.model_output) any = any || m != 0;
    EXPECT_EQ(f.points.kinds.empty(), !any) << path;
    EXPECT_EQ(f.points.units.empty(), !any) << path;
  }
}

// ---- analog ------------------------------------------------------------------------------------

// The analog words of a C3D, decoded here from the data section: after the 4 × points words of
// each frame, samples_per_frame × channels words, sample-major. Intel files only.
std::vector<float> analog_words(const bytes_t& bytes, const c3d_file& f) {
  std::vector<float> out;
  const bool is_float = f.info.storage == c3d_storage::float32;
  const std::size_t w = is_float ? 4 : 2;
  const std::size_t data = (std::size_t(f.info.data_start_block) - 1) * 512;
  const bool is_unsigned = f.info.parameter("ANALOG", "FORMAT") != nullptr &&
                           f.info.parameter("ANALOG", "FORMAT")->strings.at(0) == "UNSIGNED";
  for (std::size_t fr = 0; fr < f.points.frames; ++fr) {
    const std::size_t at = data + fr * f.info.frame_bytes + 4 * f.info.point_count * w;
    for (std::size_t k = 0; k < f.info.analog_words_per_frame; ++k) {
      const std::uint8_t* p = bytes.data() + at + k * w;
      if (is_float) {
        float v;
        std::memcpy(&v, p, 4);
        out.push_back(v);
      } else if (is_unsigned) {
        out.push_back(float(std::uint16_t(p[0] | (p[1] << 8))));
      } else {
        out.push_back(float(std::int16_t(std::uint16_t(p[0] | (p[1] << 8)))));
      }
    }
  }
  return out;
}

TEST(C3dAnalog, EveryIntelFileHoldsItsAnalogWordsAsStored) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  std::size_t files = 0;
  for (const auto& path : every_c3d()) {
    bytes_t bytes;
    const auto f = read_path(path, &bytes);
    const auto& a = f.points.analog;
    if (f.info.analog_words_per_frame == 0) {
      EXPECT_EQ(a.channel_count(), 0U) << path;
      continue;
    }
    ASSERT_EQ(a.channel_count(), f.info.analog_channels) << path;
    ASSERT_EQ(a.samples_per_frame * a.channel_count(), f.info.analog_words_per_frame) << path;
    ASSERT_EQ(a.stored.size(), f.points.frames * f.info.analog_words_per_frame) << path;
    ASSERT_EQ(a.scale.size(), a.channel_count()) << path;
    ASSERT_EQ(a.offset.size(), a.channel_count()) << path;
    ASSERT_EQ(a.units.size(), a.channel_count()) << path;
    ASSERT_EQ(a.descriptions.size(), a.channel_count()) << path;
    EXPECT_GT(a.rate_hz, 0) << path;
    if (f.info.processor != c3d_processor::intel) continue;  // the twins below cover DEC, MIPS
    const auto words = analog_words(bytes, f);
    ASSERT_EQ(words.size(), a.stored.size()) << path;
    for (std::size_t i = 0; i < words.size(); ++i) {
      // Bit for bit (a NaN too).
      ASSERT_EQ(std::memcmp(&words[i], &a.stored[i], 4), 0) << path << " word " << i;
    }
    ++files;
  }
  EXPECT_GE(files, 68U);
}

// The same trial in Intel, DEC and MIPS, int16 and float: the same analog numbers.
TEST(C3dAnalog, SixEncodingsOfOneTrialHoldTheSameAnalog) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  const std::vector<std::vector<fs::path>> sets = {
      {knotstream::test::corpus_file("Eb015pi.c3d"), knotstream::test::corpus_file("Eb015vi.c3d"),
       knotstream::test::corpus_file("Eb015si.c3d"), knotstream::test::corpus_file("Eb015pr.c3d"),
       knotstream::test::corpus_file("Eb015vr.c3d"), knotstream::test::corpus_file("Eb015sr.c3d")},
      {knotstream::test::c3d_org_dir() / "sample_02__pc_int.c3d",
       knotstream::test::c3d_org_dir() / "sample_02__dec_int.c3d",
       knotstream::test::c3d_org_dir() / "sample_02__sgi_int.c3d",
       knotstream::test::c3d_org_dir() / "sample_02__pc_real.c3d",
       knotstream::test::c3d_org_dir() / "sample_02__dec_real.c3d",
       knotstream::test::c3d_org_dir() / "sample_02__sgi_real.c3d"}};
  for (const auto& set : sets) {
    const auto first = read_path(set[0]);
    const auto& a = first.points.analog;
    ASSERT_EQ(a.channel_count(), 16U) << set[0];
    EXPECT_EQ(a.samples_per_frame, 4U);
    EXPECT_EQ(a.rate_hz, 200.0);
    EXPECT_EQ(a.labels[0], "FX1");
    EXPECT_EQ(a.descriptions[0], "FORCE X-COMP 1");
    EXPECT_EQ(a.units[0], "nt");
    EXPECT_EQ(a.scale[0], double(-0.86F));
    EXPECT_EQ(a.offset[0], 2048.0);
    EXPECT_EQ(a.general_scale, 0.5);
    for (std::size_t k = 1; k < set.size(); ++k) {
      const auto other = read_path(set[k]);
      const auto& b = other.points.analog;
      EXPECT_EQ(b.labels, a.labels) << set[k];
      EXPECT_EQ(b.units, a.units) << set[k];
      EXPECT_EQ(b.scale, a.scale) << set[k];
      EXPECT_EQ(b.offset, a.offset) << set[k];
      EXPECT_EQ(b.general_scale, a.general_scale) << set[k];
      EXPECT_EQ(b.rate_hz, a.rate_hz) << set[k];
      EXPECT_EQ(b.stored, a.stored) << set[k];
    }
  }
}

// ANALOG:FORMAT "UNSIGNED": words 0 .. 65535 and offsets near 32768 (stored as int16, negative).
TEST(C3dAnalog, UnsignedWordsAndOffsetsAreUnsigned) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  for (const auto& path : {knotstream::test::corpus_file("shd01.c3d"),
                           knotstream::test::c3d_org_dir() / "sample_17__128analogchannels.c3d"}) {
    const auto f = read_path(path);
    const auto& a = f.points.analog;
    ASSERT_GT(a.channel_count(), 0U) << path;
    for (float s : a.stored) ASSERT_TRUE(s >= 0 && s <= 65535) << path;
    // Read as unsigned, the offsets sit in the middle of the words: every channel's mean word is
    // within 16384 counts (a quarter of the range) of its offset (signed, they would be 65536
    // apart).
    for (std::size_t c = 0; c < a.channel_count(); ++c) {
      double sum = 0;
      for (std::size_t s = 0; s < a.sample_count(); ++s) sum += a.stored[s * a.channel_count() + c];
      EXPECT_NEAR(sum / double(a.sample_count()), a.offset[c], 16384) << path << " " << a.labels[c];
    }
  }
}

TEST(C3dAnalog, AnalogOnlyFilesReadEveryChannel) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  for (const char* name : {"sample_00__Cometa_Systems__EMG_Data_Cometa.c3d", "sample_30__emgwl.c3d",
                           "sample_35__Mega_Electronics_Isokinetic_EMG_Angle_Torque_Sample_File.c3d"}) {
    bytes_t bytes;
    const auto f = read_path(knotstream::test::c3d_org_dir() / name, &bytes);
    const auto& a = f.points.analog;
    EXPECT_EQ(f.points.marker_count(), 0U) << name;
    ASSERT_GT(a.channel_count(), 0U) << name;
    EXPECT_EQ(a.channel_count(), f.info.analog_channels) << name;
    // Every whole frame of the data section is read: the frames come from the analog data.
    const std::size_t data = (std::size_t(f.info.data_start_block) - 1) * 512;
    EXPECT_EQ(f.points.frames, std::min<std::size_t>(f.info.declared_frames,
                                                     (bytes.size() - data) / f.info.frame_bytes))
        << name;
    EXPECT_EQ(a.sample_count(), f.points.frames * a.samples_per_frame) << name;
    EXPECT_EQ(a.rate_hz, f.info.analog_rate_hz) << name;
    EXPECT_EQ(analog_words(bytes, f), a.stored) << name;
  }
}

// ---- parameter section -------------------------------------------------------------------------

TEST(C3dParameters, TheSectionIsKeptAsStored) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  for (const auto& path : every_c3d()) {
    bytes_t bytes;
    const auto f = read_path(path, &bytes);
    const auto& p = f.points.parameters;
    ASSERT_EQ(p.format, 1) << path;
    EXPECT_EQ(p.processor, std::uint8_t(f.info.processor)) << path;
    const std::size_t start = (std::size_t(f.info.parameter_block) - 1) * 512;
    ASSERT_GE(p.bytes.size(), 4U) << path;
    ASSERT_LE(start + p.bytes.size(), bytes.size()) << path;
    EXPECT_TRUE(std::equal(p.bytes.begin(), p.bytes.end(), bytes.begin() + std::ptrdiff_t(start)))
        << path;
    // Every parameter the reader found lies inside the kept bytes.
    for (const auto& g : f.info.groups) {
      for (const auto& q : g.parameters) {
        EXPECT_LT(q.offset - start, p.bytes.size()) << path << " " << g.name << ":" << q.name;
      }
    }
  }
}

}  // namespace
