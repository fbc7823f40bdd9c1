#include "knotstream/core/result.hpp"

#include <gtest/gtest.h>

namespace knotstream {
namespace {

result<int> parse_digit(char c, std::uint64_t at) {
  if (c < '0' || c > '9') return make_error("not a digit", at);
  return c - '0';
}

TEST(Result, CarriesValueOrErrorWithOffset) {
  auto good = parse_digit('7', 0);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 7);

  auto bad = parse_digit('x', 42);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.err().offset, 42u);
  EXPECT_EQ(bad.err().describe(), "not a digit (at byte 42)");
}

TEST(Result, VoidResultAndErrorWithoutOffset) {
  result<void> fine;
  EXPECT_TRUE(fine.ok());
  result<void> failed = make_error("disk full");
  EXPECT_FALSE(failed.ok());
  EXPECT_EQ(failed.err().describe(), "disk full");
}

}  // namespace
}  // namespace knotstream
