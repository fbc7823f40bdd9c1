// The whole trial through a session (#18 items 1 and 2): model outputs bounded in their own unit
// through the DESCRIPTOR's channel table, and analog data and the source's parameter section kept
// exactly, from compress_to_recording to the trajectory a reader builds (sample_decoder +
// trial_records).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/bound_check.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/session/trial_records.hpp"
#include "knotstream/test/trial_check.hpp"

namespace knotstream::session {
namespace {

// Two markers walking, three joint angles (deg), one moment (Nmm/kg) and one power (W), 100 Hz.
trajectory gait_with_model_outputs(std::size_t frames = 600) {
  trajectory t;
  t.rate_hz = 100;
  t.first_frame = 1;
  t.labels = {"LASI", "RASI", "LHipAngles", "LKneeAngles", "LAnkleAngles", "LHipMoment", "LHipPower"};
  t.kinds = {channel_kind::marker, channel_kind::marker, channel_kind::angle, channel_kind::angle,
             channel_kind::angle,  channel_kind::moment, channel_kind::power};
  t.units = {"mm", "mm", "deg", "deg", "deg", "Nmm/kg", "W"};
  t.resize(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double s = double(f) / t.rate_hz;
    const double w = 2 * M_PI * s;  // one stride a second
    const double values[7][3] = {
        {1000 * s, 120 + 10 * std::sin(w), 950 + 15 * std::cos(2 * w)},
        {1000 * s, -120 + 10 * std::sin(w), 950 + 15 * std::cos(2 * w)},
        {30 * std::sin(w) + 0.3 * std::sin(37 * w), 5 * std::cos(w), 8 * std::sin(2 * w)},
        {60 * std::max(0.0, std::sin(w)) + 2 * std::sin(11 * w), 3 * std::sin(w), 2 * std::cos(w)},
        {15 * std::sin(w + 1), 4 * std::sin(3 * w), 1 * std::cos(w)},
        {900 * std::sin(w), 120 * std::cos(w), 40 * std::sin(5 * w)},
        {2.5 * std::sin(2 * w), 0.4 * std::cos(w), 0.1 * std::sin(7 * w)},
    };
    for (std::size_t c = 0; c < 7; ++c) {
      t.positions_mm[t.index(f, c)] = vec3{values[c][0], values[c][1], values[c][2]};
      t.valid[t.index(f, c)] = 1;
    }
  }
  return t;
}

struct read_back {
  trajectory t;
  std::vector<protocol::descriptor> descriptors;
};

// What a reader of the file gets: the decoded frames and the trial's records, as the tools build it.
read_back read_file(const std::vector<std::uint8_t>& file) {
  read_back out;
  const auto contents = protocol::read_recording(file);
  EXPECT_FALSE(contents.failure.has_value());
  sample_decoder decoder;
  trial_records trial;
  std::vector<decoded_frame> frames;
  for (const auto& r : contents.records) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) out.descriptors.push_back(*d);
    trial.on_record(r);
    EXPECT_TRUE(decoder.on_record(r, frames).ok());
  }
  decoder.finish(frames);
  if (out.descriptors.empty()) return out;
  const auto& d = out.descriptors.front();
  out.t.labels = d.labels;
  out.t.rate_hz = d.rate_hz;
  out.t.first_frame = static_cast<std::int64_t>(d.first_frame);
  out.t.resize(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    for (std::size_t c = 0; c < d.labels.size(); ++c) {
      if (!frames[i].valid[c]) continue;
      out.t.positions_mm[out.t.index(i, c)] = frames[i].positions_mm[c];
      out.t.valid[out.t.index(i, c)] = 1;
    }
  }
  EXPECT_TRUE(trial.apply(d, out.t).ok());
  return out;
}

TEST(Trial, ModelOutputsAreBoundedInTheirOwnUnit) {
  const auto t = gait_with_model_outputs();
  pipeline_config pc;
  pc.error_bound_mm = 5;
  auto rec = compress_to_recording(t, pc, source_identity::of(t));
  ASSERT_TRUE(rec.ok()) << rec.err().message;
  const auto back = read_file(rec->bytes);
  ASSERT_EQ(back.descriptors.size(), 1u);
  const auto& d = back.descriptors.front();
  ASSERT_EQ(d.position_units, protocol::units::per_channel);
  ASSERT_EQ(d.channels.size(), t.labels.size());
  // 5 mm through the codec; 0.1 deg needs 5 x 2^-6 = 0.078; 1 Nmm/kg 5 x 2^-3; 0.01 W 5 x 2^-9.
  EXPECT_EQ(d.channels[0].kind, channel_kind::marker);
  EXPECT_EQ(d.channels[0].scale_exponent, 0);
  EXPECT_EQ(d.channels[2].kind, channel_kind::angle);
  EXPECT_EQ(d.channels[2].unit, "deg");
  EXPECT_DOUBLE_EQ(d.channels[2].error_bound, 0.1);
  EXPECT_EQ(d.channels[2].scale_exponent, 6);
  EXPECT_EQ(d.channels[5].scale_exponent, 3);
  EXPECT_EQ(d.channels[6].scale_exponent, 9);
  EXPECT_EQ(back.t.kinds, t.kinds);
  EXPECT_EQ(back.t.units, t.units);

  const auto report = check_bounds(t, back.t, d.channels);
  EXPECT_EQ(report.violations(), 0u);
  EXPECT_EQ(report.validity_mismatches, 0u);
  ASSERT_EQ(report.groups.size(), 4u);  // markers, angles, moments, powers
  for (const auto& g : report.groups) {
    EXPECT_GT(g.samples, 0u);
    EXPECT_LE(g.max, g.bound) << to_string(g.kind);
  }
  // The angles really were bounded in degrees: with the 5 mm bound applied to their numbers they
  // would decode up to degrees off, as they did before the channel table.
  EXPECT_LE(report.groups[1].max, 0.1);
  EXPECT_GT(report.groups[1].max, 0.0);
}

TEST(Trial, MarkersOnlyKeepTheMillimetreDescriptor) {
  auto t = gait_with_model_outputs(200);
  t.kinds.clear();
  t.units.clear();
  auto rec = compress_to_recording(t, pipeline_config{}, source_identity::of(t));
  ASSERT_TRUE(rec.ok());
  const auto back = read_file(rec->bytes);
  ASSERT_EQ(back.descriptors.size(), 1u);
  EXPECT_EQ(back.descriptors.front().position_units, protocol::units::millimetres);
  EXPECT_TRUE(back.descriptors.front().channels.empty());
  EXPECT_TRUE(back.t.kinds.empty());
}

TEST(Trial, ABoundThatCannotBeGivenInAChannelsUnitIsRefused) {
  auto t = gait_with_model_outputs(50);
  t.units[2] = t.units[3] = t.units[4] = "grad";
  const auto p = session_pipeline::create(pipeline_config{}, source_identity::of(t));
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.err().message.find("'LHipAngles'"), std::string::npos) << p.err().message;
  EXPECT_NE(p.err().message.find("'grad'"), std::string::npos) << p.err().message;
  // Given in the channels' own unit, it is taken.
  pipeline_config pc;
  pc.model_bounds.angle = quantity{0.1, "grad"};
  EXPECT_TRUE(session_pipeline::create(pc, source_identity::of(t)).ok());
}

TEST(Trial, AnalogDataAndParametersComeBackExactly) {
  auto t = gait_with_model_outputs(250);  // 2.5 s: three ANALOG records of a second or less
  auto& a = t.analog;
  a.rate_hz = 1000;
  a.samples_per_frame = 10;
  a.labels = {"Fx1", "Fy1", "EMG"};
  a.descriptions = {"force plate 1", "force plate 1", ""};
  a.units = {"N", "N", "V"};
  a.scale = {0.5, 0.5, 1e-4};
  a.offset = {2048, 2048, 0};
  a.general_scale = 1;
  a.stored.resize(t.frames * a.samples_per_frame * a.channel_count());
  for (std::size_t s = 0; s < t.frames * a.samples_per_frame; ++s) {
    a.stored[s * 3 + 0] = float(std::lround(2048 + 1500 * std::sin(double(s) / 300)));
    a.stored[s * 3 + 1] = float(std::lround(2048 - 30 * std::cos(double(s) / 70)));
    a.stored[s * 3 + 2] = float(std::sin(double(s) * 1.7) * 0.731);  // not integers
  }
  a.stored[17] = -0.0f;
  t.parameters = source_parameters{1, 84, std::vector<std::uint8_t>(3000)};
  for (std::size_t i = 0; i < t.parameters.bytes.size(); ++i) t.parameters.bytes[i] = std::uint8_t(i * 7 + i / 13);
  for (const std::uint16_t version : {std::uint16_t{1}, std::uint16_t{2}}) {
    protocol::recording_options file;
    file.version = version;
    auto rec = compress_to_recording(t, pipeline_config{}, source_identity::of(t), file);
    ASSERT_TRUE(rec.ok()) << rec.err().message;
    const auto back = read_file(rec->bytes);
    test::expect_same_analog(a, back.t.analog, "file version " + std::to_string(version));
    EXPECT_EQ(back.t.parameters.bytes, t.parameters.bytes);
    EXPECT_EQ(back.t.parameters.processor, 84);
  }
}

}  // namespace
}  // namespace knotstream::session
