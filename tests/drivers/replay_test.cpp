// The replay source: the recording's frames, unpaced or paced, looping, and resampled.
#include <gtest/gtest.h>

#include <cmath>

#include "knotstream/drivers/replay_source.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
using knotstream::marker_status;

TEST(Replay, UnpacedPlaysEveryFrameOfTheRecordingOnce) {
  const auto rec = knotstream::test::bundled_trajectory();
  kd::replay_source src(rec, {.rate_hz = 0, .paced = false, .loop = false});
  knotstream::test::recording_sink sink;
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) == 1; }));
  src.stop();
  ASSERT_EQ(sink.frames.size(), rec.frames);
  EXPECT_EQ(sink.events.front().kind, kd::source_event_kind::connected);
  EXPECT_EQ(sink.events.back().message, "end of recording");
  for (std::size_t f = 0; f < rec.frames; ++f) {
    const auto& fr = sink.frames[f];
    ASSERT_EQ(fr.counter, f);
    EXPECT_EQ(fr.device_time_us, static_cast<std::uint64_t>(std::llround(double(f) * 1e6 / 240.0)));
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      ASSERT_EQ(fr.valid(m), rec.is_valid(f, m));
      if (rec.is_valid(f, m)) {
        EXPECT_EQ(fr.positions_mm[m], rec.at(f, m));
      }
    }
  }
  EXPECT_EQ(src.stats().frames, rec.frames);
}

TEST(Replay, LoopsWithARunningCounterAndStopsOnRequest) {
  const auto rec = knotstream::test::bundled_trajectory();
  kd::replay_source src(rec, {.rate_hz = 0, .paced = false, .loop = true});
  knotstream::test::recording_sink sink;
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() > 2 * rec.frames + 5; }));
  src.stop();
  const auto& again = sink.frames[rec.frames + 3];
  EXPECT_EQ(again.counter, rec.frames + 3);
  EXPECT_EQ(again.positions_mm[0], sink.frames[3].positions_mm[0]);
  EXPECT_EQ(sink.events.back().message, "replay stopped");
}

TEST(Replay, PacedDeliversInOrderAndStops) {
  kd::replay_source src(knotstream::test::bundled_trajectory(), {.rate_hz = 0, .paced = true, .loop = false});
  knotstream::test::recording_sink sink;
  src.start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 24; }));
  src.stop();
  for (std::size_t i = 1; i < sink.frames.size(); ++i) {
    EXPECT_EQ(sink.frames[i].counter, i);
    EXPECT_GE(sink.frames[i].host_time_ns, sink.frames[i - 1].host_time_ns);
  }
}

TEST(Replay, ResamplesTo1000HzThroughTheOriginalSamples) {
  const auto rec = knotstream::test::bundled_trajectory();
  const auto up = kd::resample_cubic(rec, 1000);
  EXPECT_EQ(up.rate_hz, 1000);
  EXPECT_EQ(up.frames, static_cast<std::size_t>(std::floor(double(rec.frames - 1) * 1000 / 240)) + 1);
  // Output frame 25 k is source frame 6 k: the spline passes through the samples.
  std::size_t checked = 0;
  for (std::size_t j = 0; j < up.frames; j += 25) {
    const std::size_t f = j * 6 / 25;
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      ASSERT_EQ(up.is_valid(j, m), rec.is_valid(f, m)) << j << ' ' << m;
      if (!rec.is_valid(f, m)) continue;
      EXPECT_NEAR(up.at(j, m).x, rec.at(f, m).x, 1e-9);
      EXPECT_NEAR(up.at(j, m).z, rec.at(f, m).z, 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
  // Between samples the spline stays close to the linear interpolation of smooth gait data.
  double worst = 0;
  for (std::size_t j = 0; j + 1 < up.frames; ++j) {
    const double s = double(j) * 0.24;
    const auto f = static_cast<std::size_t>(s);
    if (f + 1 >= rec.frames) break;
    for (std::size_t m = 0; m < rec.marker_count(); ++m) {
      if (!rec.is_valid(f, m) || !rec.is_valid(f + 1, m) || !up.is_valid(j, m)) continue;
      const double b = s - double(f);
      const auto lin = (1 - b) * rec.at(f, m) + b * rec.at(f + 1, m);
      worst = std::max(worst, knotstream::distance(lin, up.at(j, m)));
    }
  }
  EXPECT_LT(worst, 5.0);  // mm, at 240 Hz sampling of walking
  // A gap stays a gap.
  for (std::size_t m = 0; m < rec.marker_count(); ++m)
    for (std::size_t f = 1; f + 1 < rec.frames; ++f)
      if (!rec.is_valid(f - 1, m) && !rec.is_valid(f, m) && !rec.is_valid(f + 1, m)) {
        const auto j = static_cast<std::size_t>(std::llround(double(f) / 0.24));
        EXPECT_FALSE(up.is_valid(j, m));
      }
}

TEST(Replay, RejectsRatesAbove1000Hz) {
  EXPECT_THROW(kd::replay_source(knotstream::test::bundled_trajectory(), {.rate_hz = 2000}), std::invalid_argument);
  EXPECT_THROW(kd::replay_source::from_file("/nonexistent/file.c3d"), std::runtime_error);
}
