#pragma once
/// \file
/// A trial's analog data compared field by field, the stored numbers bit for bit: for the tests
/// of everything that carries it (formats, session, tools). Header-only.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "knotstream/core/trajectory.hpp"

namespace knotstream::test {

/// `actual` is `expected` (analog_set::identical), each field checked on its own so that a
/// failure names it.
inline void expect_same_analog(const analog_set& expected, const analog_set& actual, const std::string& what = {}) {
  ASSERT_EQ(actual.labels, expected.labels) << what;
  EXPECT_EQ(actual.descriptions, expected.descriptions) << what;
  EXPECT_EQ(actual.units, expected.units) << what;
  EXPECT_EQ(actual.scale, expected.scale) << what;
  EXPECT_EQ(actual.offset, expected.offset) << what;
  EXPECT_EQ(actual.general_scale, expected.general_scale) << what;
  EXPECT_EQ(actual.rate_hz, expected.rate_hz) << what;
  EXPECT_EQ(actual.samples_per_frame, expected.samples_per_frame) << what;
  ASSERT_EQ(actual.stored.size(), expected.stored.size()) << what;
  EXPECT_TRUE(expected.stored.empty() ||
              std::memcmp(actual.stored.data(), expected.stored.data(), expected.stored.size() * sizeof(float)) == 0)
      << what << ": the stored numbers differ";
  EXPECT_TRUE(actual.identical(expected)) << what;
}

}  // namespace knotstream::test
