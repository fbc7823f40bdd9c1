#include "knotstream/core/units.hpp"

#include <gtest/gtest.h>

namespace knotstream {
namespace {

TEST(Units, LengthsConvertToMillimetres) {
  EXPECT_DOUBLE_EQ(*parse_length_mm("0.5cm"), 5.0);
  EXPECT_DOUBLE_EQ(*parse_length_mm("5 mm"), 5.0);
  EXPECT_DOUBLE_EQ(*parse_length_mm("0.002m"), 2.0);
}

TEST(Units, LengthErrorsSayWhatIsWrong) {
  // A bare number is refused everywhere, naming the units (it once meant cm in `compress`).
  ASSERT_FALSE(parse_length_mm("5").ok());
  EXPECT_NE(parse_length_mm("5").err().message.find("needs a unit: um, mm, cm or m"), std::string::npos);
  EXPECT_FALSE(parse_length_mm("0.5 ").ok());
  EXPECT_NE(parse_length_mm("2 furlongs").err().message.find("unknown length unit"), std::string::npos);
  EXPECT_FALSE(parse_length_mm("cm").ok());
  EXPECT_FALSE(parse_length_mm("").ok());
}

TEST(Units, DurationsConvertToMicroseconds) {
  using std::chrono::microseconds;
  EXPECT_EQ(*parse_duration("100ms"), microseconds(100'000));
  EXPECT_EQ(*parse_duration("1.5s"), microseconds(1'500'000));
  EXPECT_EQ(*parse_duration("2min"), microseconds(120'000'000));
  EXPECT_EQ(*parse_duration("250us"), microseconds(250));
  EXPECT_FALSE(parse_duration("100").ok());
  EXPECT_FALSE(parse_duration("-1s").ok());
  EXPECT_FALSE(parse_duration("1 fortnight").ok());
}


// A model output's bound is given in a unit of its kind; a unit of another kind, or none, is an
// error naming the accepted ones.
TEST(Units, BoundsOfEachKindTakeTheirOwnUnits) {
  EXPECT_EQ(*parse_bound("0.1deg", channel_kind::angle), (quantity{0.1, "deg"}));
  EXPECT_EQ(*parse_bound("1 Nmm/kg", channel_kind::moment), (quantity{1, "Nmm/kg"}));
  EXPECT_EQ(*parse_bound("0.5cm", channel_kind::marker), (quantity{5, "mm"}));
  EXPECT_EQ(*parse_bound("0.001", channel_kind::scalar), (quantity{0.001, ""}));
  const auto bare = parse_bound("0.1", channel_kind::angle);
  ASSERT_FALSE(bare.ok());
  EXPECT_NE(bare.err().message.find("deg or rad"), std::string::npos) << bare.err().message;
  const auto other = parse_bound("0.1mm", channel_kind::angle);
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.err().message.find("unknown angle unit 'mm'"), std::string::npos) << other.err().message;
  EXPECT_FALSE(parse_bound("-1N", channel_kind::force).ok());
}

TEST(Units, BoundsConvertToTheChannelsUnit) {
  EXPECT_DOUBLE_EQ(*in_unit({1, "Nmm"}, "Nm"), 0.001);
  EXPECT_DOUBLE_EQ(*in_unit({0.001, "Nm"}, "Nmm"), 1);
  EXPECT_DOUBLE_EQ(*in_unit({0.1, "deg"}, "degrees"), 0.1);
  EXPECT_NEAR(*in_unit({1, "deg"}, "rad"), 0.017453292519943295, 1e-18);
  // A normalised channel takes an absolute bound in its own numbers; not the other way round.
  EXPECT_DOUBLE_EQ(*in_unit({1, "Nmm"}, "Nmm/kg"), 1);
  EXPECT_FALSE(in_unit({1, "Nmm/kg"}, "Nmm").has_value());
  // A bare number is in the channel's own unit; units of other kinds never convert.
  EXPECT_DOUBLE_EQ(*in_unit({0.5, ""}, "whatever"), 0.5);
  EXPECT_FALSE(in_unit({0.1, "deg"}, "mm").has_value());
  EXPECT_FALSE(in_unit({0.1, "deg"}, "grad").has_value());
}
}  // namespace
}  // namespace knotstream
