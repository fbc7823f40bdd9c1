#include "knotstream/daemon/glob.hpp"

#include <gtest/gtest.h>

#include <string>

namespace knotstream::daemon {
namespace {

TEST(Glob, MatchesLabelsAndWildcards) {
  EXPECT_TRUE(glob_match("LASI", "LASI"));
  EXPECT_TRUE(glob_match("L*", "LASI"));
  EXPECT_TRUE(glob_match("*S?", "LASI"));
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_FALSE(glob_match("R*", "LASI"));
  EXPECT_FALSE(glob_match("LAS", "LASI"));
  EXPECT_TRUE(any_label_matches({"x", "R*"}, {"LASI", "RASI"}));
  EXPECT_FALSE(any_label_matches({"Q*"}, {"LASI", "RASI"}));
  // Hostile patterns stay fast.
  EXPECT_FALSE(glob_match(std::string(200, '*') + "b", std::string(5000, 'a')));
}

}  // namespace
}  // namespace knotstream::daemon
