#include <gtest/gtest.h>

#include "knotstream/formats/csv.hpp"

namespace {

using knotstream::trajectory;
using knotstream::vec3;

TEST(Csv, HeaderRowsAndEmptyCellsForGaps) {
  trajectory t;
  t.rate_hz = 4;
  t.first_frame = 5;
  t.labels = {"LASI", "R,ASI"};
  t.resize(2);
  t.positions_mm[0] = vec3{1.5, -2, 3};
  t.valid[0] = 1;
  t.positions_mm[3] = vec3{0.1, 1e-7, 123456.75};
  t.valid[3] = 1;
  EXPECT_EQ(knotstream::formats::write_csv(t),
            "frame,time_s,LASI_x,LASI_y,LASI_z,\"R,ASI_x\",\"R,ASI_y\",\"R,ASI_z\"\n"
            "5,0,1.5,-2,3,,,\n"
            "6,0.25,,,,0.1,1e-07,123456.75\n");
}

TEST(Csv, UnknownRateLeavesTimeEmpty) {
  trajectory t;
  t.labels = {"A"};
  t.resize(1);
  EXPECT_EQ(knotstream::formats::write_csv(t), "frame,time_s,A_x,A_y,A_z\n1,,,,\n");
}

}  // namespace
