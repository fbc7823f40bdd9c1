// The whole trial through a recording (#18 items 1 and 2), on real data: every C3D of the corpus
// and of the c3d.org suite with analog channels or model outputs goes the way `knotstream compress`
// and `decode` to .c3d take it: session::compress_to_recording (default pipeline_config) -> the
// recording's bytes -> drivers::decode_knotstream_recording -> formats::write_c3d ->
// formats::read_c3d. The analog stored numbers come back bit for bit with their labels, scale,
// offset and rate; every parameter group the writer does not state itself (FORCE_PLATFORM, EVENT,
// SUBJECTS, ...) comes back with the same types, dimensions, numbers and strings; model outputs
// keep their kinds and units, each channel within its DESCRIPTOR channel-table bound in its unit.
// Files of analog channels alone (no points) are sessions of zero channels and come back the same.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <variant>
#include <vector>

#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/bound_check.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/trial_check.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using knotstream::trajectory;
using knotstream::formats::c3d_file;

std::string upper(std::string s) {
  for (auto& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// POINT and ANALOG are stated by the writer from the trajectory (their kept parts are compared as
// the trajectory's), and TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD from its frames
// (formats/src/c3d_writer.cpp, is_computed); every other parameter is the source's.
bool stated_by_writer(const std::string& group, const std::string& name) {
  return group == "POINT" || group == "ANALOG" ||
         (group == "TRIAL" && (name == "ACTUAL_START_FIELD" || name == "ACTUAL_END_FIELD"));
}

bool same_numbers(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i] && !(std::isnan(a[i]) && std::isnan(b[i]))) return false;
  }
  return true;
}

struct through_recording {
  trajectory decoded;
  std::vector<knotstream::protocol::channel_info> channels;  // one per channel, from the DESCRIPTOR
};

through_recording compress_and_decode(const trajectory& t, const std::string& what) {
  through_recording out;
  auto rec = knotstream::session::compress_to_recording(t, knotstream::session::pipeline_config{},
                                                        knotstream::session::source_identity::of(t));
  EXPECT_TRUE(rec.ok()) << what << ": " << (rec.ok() ? "" : rec.err().describe());
  if (!rec.ok()) return out;
  auto d = knotstream::drivers::decode_knotstream_recording(rec->bytes);
  EXPECT_TRUE(d.ok()) << what << ": " << (d.ok() ? "" : d.err().describe());
  if (!d.ok()) return out;
  out.decoded = std::move(d.value());
  const auto contents = knotstream::protocol::read_recording(rec->bytes);
  for (const auto& r : contents.records) {
    if (const auto* desc = std::get_if<knotstream::protocol::descriptor>(&r.body)) {
      out.channels = knotstream::session::channel_bounds(*desc);
      break;
    }
  }
  return out;
}

std::vector<fs::path> every_c3d() {
  auto files = knotstream::test::corpus_files(".c3d");
  for (const auto& f : knotstream::test::c3d_org_files()) files.push_back(f);
  return files;
}

TEST(TrialThroughRecording, AnalogParametersAndModelOutputsOfEveryFileComeBack) {
  KNOTSTREAM_REQUIRE_CORPUS();
  KNOTSTREAM_REQUIRE_C3D_ORG();
  std::size_t files = 0, analog_only = 0, with_analog = 0, with_model_outputs = 0, with_force_plates = 0, parameters = 0;
  for (const auto& path : every_c3d()) {
    const std::string what = path.filename().string();
    auto r = knotstream::formats::read_c3d(knotstream::test::read_bytes(path));
    ASSERT_TRUE(r.ok()) << what << ": " << r.err().describe();
    const c3d_file& before = *r;
    const trajectory& a = before.points;
    bool model_outputs = false;
    for (std::size_t c = 0; c < a.marker_count(); ++c) model_outputs |= knotstream::is_model_output(a.kind(c));
    const bool analog = a.analog.channel_count() > 0;
    if (!analog && !model_outputs) continue;
    ++files;
    // Analog alone (the EMG files of c3d.org): a session of zero channels (#18 item 20).
    analog_only += a.marker_count() == 0 ? 1 : 0;

    const auto rec = compress_and_decode(a, what);
    auto written = knotstream::formats::write_c3d(rec.decoded);
    ASSERT_TRUE(written.ok()) << what << ": " << written.err().describe();
    auto reread = knotstream::formats::read_c3d(*written);
    ASSERT_TRUE(reread.ok()) << what << ": " << reread.err().describe();
    const c3d_file& after = *reread;
    const trajectory& b = after.points;

    // Analog: the stored numbers bit for bit, with what says how to read them.
    knotstream::test::expect_same_analog(a.analog, b.analog, what);
    with_analog += analog ? 1 : 0;

    // Parameters: every one the writer does not state, as the original's reader saw it.
    for (const auto& g : before.info.groups) {
      for (const auto& p : g.parameters) {
        if (stated_by_writer(upper(g.name), upper(p.name))) continue;
        if (before.info.parameter(g.name, p.name) != &p) continue;  // a name stored twice: the first
        const auto* q = after.info.parameter(g.name, p.name);
        ASSERT_NE(q, nullptr) << what << ": " << g.name << ":" << p.name << " lost";
        EXPECT_EQ(int(q->type), int(p.type)) << what << " " << g.name << ":" << p.name;
        EXPECT_EQ(q->dims, p.dims) << what << " " << g.name << ":" << p.name;
        EXPECT_TRUE(same_numbers(q->numbers, p.numbers)) << what << " " << g.name << ":" << p.name;
        EXPECT_EQ(q->characters, p.characters) << what << " " << g.name << ":" << p.name;
        EXPECT_EQ(q->strings, p.strings) << what << " " << g.name << ":" << p.name;
        EXPECT_EQ(q->description, p.description) << what << " " << g.name << ":" << p.name;
        ++parameters;
      }
    }
    if (before.info.group("FORCE_PLATFORM") != nullptr) {
      ASSERT_NE(after.info.group("FORCE_PLATFORM"), nullptr) << what;
      ++with_force_plates;
    }

    // Points: kinds and units as the original's, each channel within its own bound in its unit.
    ASSERT_EQ(b.labels, a.labels) << what;
    EXPECT_EQ(b.kinds, a.kinds) << what;
    EXPECT_EQ(b.units, a.units) << what;
    EXPECT_EQ(b.frames, a.frames) << what;
    EXPECT_EQ(b.first_frame, a.first_frame) << what;
    ASSERT_EQ(rec.channels.size(), a.marker_count()) << what;
    const auto report = knotstream::session::check_bounds(a, b, rec.channels);
    EXPECT_EQ(report.violations(), 0u) << what;
    // (A valid decoded sample at exactly the origin must not come back as a C3D gap.)
    EXPECT_EQ(report.validity_mismatches, 0u) << what;
    if (model_outputs) {
      ++with_model_outputs;
      bool other_unit = false;
      for (const auto& ch : rec.channels) other_unit |= ch.unit != "mm";
      EXPECT_TRUE(other_unit) << what << ": model outputs bounded in mm";
    }
  }
  // What the corpus and the suite hold (a folder emptied by mistake must not pass).
  EXPECT_GE(files, 98u);
  EXPECT_EQ(analog_only, 3u);
  EXPECT_GE(with_analog, 95u);
  EXPECT_GE(with_model_outputs, 12u);
  EXPECT_GE(with_force_plates, 90u);
  EXPECT_GT(parameters, 2000u);
  std::printf("%zu files (%zu of analog alone): %zu with analog, %zu with model outputs, %zu with FORCE_PLATFORM; %zu parameters compared\n",
              files, analog_only, with_analog, with_model_outputs, with_force_plates, parameters);
}

}  // namespace
