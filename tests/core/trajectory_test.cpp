#include "knotstream/core/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace knotstream {
namespace {

TEST(Trajectory, FrameMajorLayoutAndValidity) {
  trajectory t;
  t.labels = {"A", "B", "C"};
  t.rate_hz = 120;
  t.resize(4);
  ASSERT_EQ(t.positions_mm.size(), 12u);
  EXPECT_EQ(t.index(2, 1), 7u);
  EXPECT_FALSE(t.is_valid(2, 1));
  EXPECT_TRUE(std::isnan(t.at(2, 1).x));

  t.positions_mm[t.index(2, 1)] = {1, 2, 3};
  t.valid[t.index(2, 1)] = 1;
  t.valid[t.index(3, 1)] = 1;
  EXPECT_EQ(t.at(2, 1), (vec3{1, 2, 3}));
  EXPECT_EQ(t.valid_count(1), 2u);
  EXPECT_EQ(t.valid_count(0), 0u);
  EXPECT_DOUBLE_EQ(t.duration_s(), 4.0 / 120.0);
}

TEST(Trajectory, FrameAtCarriesPositionsAndOccludesInvalidSamples) {
  trajectory t;
  t.labels = {"A", "B"};
  t.resize(2);
  t.positions_mm[t.index(1, 0)] = {4, 5, 6};
  t.valid[t.index(1, 0)] = 1;
  const frame f = t.frame_at(1);
  ASSERT_EQ(f.marker_count(), 2u);
  EXPECT_EQ(f.positions_mm[0], (vec3{4, 5, 6}));
  EXPECT_TRUE(f.valid(0));
  EXPECT_EQ(f.status[1], marker_status::occluded);
  EXPECT_FALSE(f.valid(1));
}

TEST(Vec3, DistanceAndFiniteness) {
  EXPECT_DOUBLE_EQ(distance({0, 0, 0}, {3, 4, 12}), 13.0);
  EXPECT_TRUE((vec3{1, 2, 3}).finite());
  EXPECT_FALSE((vec3{1, NAN, 3}).finite());
  EXPECT_FALSE((vec3{1, 2, INFINITY}).finite());
}

}  // namespace
}  // namespace knotstream
