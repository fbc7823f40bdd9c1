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

}  // namespace
}  // namespace knotstream
