// CSV: the writer's exact text, and the reader of that layout (round trips on real recordings,
// broken input with line numbers).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/csv.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

using knotstream::trajectory;
using knotstream::vec3;
using knotstream::formats::read_csv;
using knotstream::formats::write_csv;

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
  EXPECT_EQ(write_csv(t),
            "frame,time_s,LASI_x,LASI_y,LASI_z,\"R,ASI_x\",\"R,ASI_y\",\"R,ASI_z\"\n"
            "5,0,1.5,-2,3,,,\n"
            "6,0.25,,,,0.1,1e-07,123456.75\n");
}

TEST(Csv, UnknownRateLeavesTimeEmpty) {
  trajectory t;
  t.labels = {"A"};
  t.resize(1);
  EXPECT_EQ(write_csv(t), "frame,time_s,A_x,A_y,A_z\n1,,,,\n");
}

// The cells of a CSV without quoted fields, row by row (the test's own split, not the reader).
std::vector<std::vector<std::string>> cells(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      row.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// Every corpus C3D through CSV and back: the same shape, labels, first frame, validity and rate,
// every value exactly the number its cell holds, and the same text written again.
TEST(Csv, CorpusRecordingsRoundTripAsWritten) {
  KNOTSTREAM_REQUIRE_CORPUS();
  std::size_t files = 0;
  for (const auto& path : knotstream::test::corpus_files(".c3d")) {
    const std::string name = path.filename().string();
    auto c = knotstream::formats::read_c3d(knotstream::test::read_bytes(path));
    ASSERT_TRUE(c.ok()) << name;
    const trajectory& t = c->points;
    const std::string text = write_csv(t);
    auto back = read_csv(text);
    ASSERT_TRUE(back.ok()) << name << ": " << back.err().describe();
    const trajectory& b = *back;
    EXPECT_TRUE(b.warnings.empty()) << name << ": " << b.warnings.front();
    ASSERT_EQ(b.frames, t.frames) << name;
    ASSERT_EQ(b.labels, t.labels) << name;
    EXPECT_EQ(b.kinds, t.kinds) << name;  // model outputs name their kind and unit
    EXPECT_EQ(b.units, t.units) << name;
    EXPECT_EQ(b.first_frame, t.first_frame) << name;
    EXPECT_EQ(b.rate_hz, t.rate_hz) << name;  // bit for bit: 65.03642272949219 Hz included
    ASSERT_EQ(b.valid, t.valid) << name;
    EXPECT_EQ(write_csv(b), text) << name;
    bool quoted = text.find('"') != std::string::npos;
    if (quoted) continue;  // the split below does not unquote
    const auto rows = cells(text);
    ASSERT_EQ(rows.size(), t.frames + 1) << name;
    for (std::size_t f = 0; f < t.frames; ++f) {
      for (std::size_t m = 0; m < t.marker_count(); ++m) {
        if (!b.is_valid(f, m)) continue;
        const auto& row = rows[f + 1];
        const vec3 p = b.at(f, m);
        ASSERT_EQ(p.x, std::strtod(row[2 + 3 * m].c_str(), nullptr)) << name << " frame " << f;
        ASSERT_EQ(p.y, std::strtod(row[3 + 3 * m].c_str(), nullptr)) << name << " frame " << f;
        ASSERT_EQ(p.z, std::strtod(row[4 + 3 * m].c_str(), nullptr)) << name << " frame " << f;
      }
    }
    ++files;
  }
  EXPECT_GT(files, 20U);
}

// A model output's columns say what it is: RCH.08's hip angle in degrees, its moment in Nmm.
TEST(Csv, ModelOutputColumnsNameTheirKindAndUnit) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto c = knotstream::formats::read_c3d(
      knotstream::test::read_bytes(knotstream::test::corpus_file("RCH.08.c3d")));
  ASSERT_TRUE(c.ok());
  const std::string text = write_csv(c->points);
  const std::string header = text.substr(0, text.find('\n'));
  EXPECT_NE(header.find(",LHipAngles_x (angle deg),LHipAngles_y (angle deg),LHipAngles_z (angle deg),"),
            std::string::npos);
  EXPECT_NE(header.find(",LHipMoment_x (moment Nmm),"), std::string::npos);
  EXPECT_NE(header.find(",LASI_x,LASI_y,LASI_z,"), std::string::npos);  // markers as before
  // A label holding the annotation's own text, and a scalar without a unit.
  trajectory t;
  t.labels = {"a_x (angle deg)", "b", "c"};
  t.kinds = {knotstream::channel_kind::marker, knotstream::channel_kind::scalar,
             knotstream::channel_kind::angle};
  t.units = {"mm", "", "deg"};
  t.labels[2] = "c_x (force N)";
  t.resize(1);
  const std::string small = write_csv(t);
  EXPECT_EQ(small.substr(0, small.find('\n')),
            "frame,time_s,a_x (angle deg)_x,a_x (angle deg)_y,a_x (angle deg)_z,b_x (scalar),"
            "b_y (scalar),b_z (scalar),c_x (force N)_x (angle deg),c_x (force N)_y (angle deg),"
            "c_x (force N)_z (angle deg)");
  auto back = read_csv(small);
  ASSERT_TRUE(back.ok()) << back.err().describe();
  EXPECT_EQ(back->labels, t.labels);
  EXPECT_EQ(back->kinds, t.kinds);
  EXPECT_EQ(back->units, t.units);
}

// The CSV test vectors (docs/test-vectors/*.csv, written to the byte rules of docs/formats.md)
// read back, and write_csv gives the same bytes again.
TEST(Csv, TestVectorsReadBackToTheSameBytes) {
  const std::filesystem::path dir = std::filesystem::path(KNOTSTREAM_SOURCE_DIR) / "docs" / "test-vectors";
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".csv") continue;
    const auto bytes = knotstream::test::read_bytes(entry.path());
    const std::string text(bytes.begin(), bytes.end());
    auto r = read_csv(text);
    ASSERT_TRUE(r.ok()) << entry.path() << ": " << r.err().describe();
    EXPECT_TRUE(r->warnings.empty()) << entry.path() << ": " << r->warnings.front();
    EXPECT_EQ(r->rate_hz, 100.0) << entry.path();
    EXPECT_GT(r->frames, 0U);
    EXPECT_EQ(write_csv(*r), text) << entry.path();
    ++files;
  }
  EXPECT_GE(files, 5U);
}

TEST(Csv, QuotedLabelsAndLineEndingsReadBack) {
  trajectory t;
  t.rate_hz = 100;
  t.labels = {"a,b", "say \"hi\"", "two\nlines", ""};
  t.resize(3);
  for (std::size_t i = 0; i < t.valid.size(); i += 2) {
    t.positions_mm[i] = vec3{double(i), -0.5, 1e-300};
    t.valid[i] = 1;
  }
  const std::string text = write_csv(t);
  for (const std::string& variant : {text, [&] {
         std::string crlf;
         for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
         return crlf;
       }()}) {
    auto r = read_csv(variant);
    ASSERT_TRUE(r.ok()) << r.err().describe();
    EXPECT_EQ(r->labels[0], "a,b");
    EXPECT_EQ(r->labels[1], "say \"hi\"");
    // CRLF inside a quoted label stays as written.
    EXPECT_EQ(r->labels[2].substr(0, 3), "two");
    EXPECT_EQ(r->labels[3], "");
    EXPECT_EQ(r->valid, t.valid);
    EXPECT_EQ(r->rate_hz, 100.0);
    for (std::size_t i = 0; i < t.valid.size(); ++i) {
      if (t.valid[i]) {
        EXPECT_EQ(r->positions_mm[i], t.positions_mm[i]);
      }
    }
  }
}

TEST(Csv, RateFromFixedDecimalTimesAndFromTheOption) {
  // 240 Hz written with 6 decimals (not the writer's shortest form): 240 exactly, no warning.
  std::string text = "frame,time_s,A_x,A_y,A_z\n";
  for (int f = 0; f < 500; ++f) {
    char time[32];
    std::snprintf(time, sizeof time, "%.6f", f / 240.0);
    text += std::to_string(f + 1) + "," + time + ",1,2,3\n";
  }
  auto r = read_csv(text);
  ASSERT_TRUE(r.ok()) << r.err().describe();
  EXPECT_EQ(r->rate_hz, 240.0);
  EXPECT_TRUE(r->warnings.empty()) << r->warnings.front();

  const std::string untimed = "frame,time_s,A_x,A_y,A_z\n1,,1,2,3\n2,,,,\n";
  auto u = read_csv(untimed);
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(u->rate_hz, 0.0);
  ASSERT_EQ(u->warnings.size(), 1U);
  auto o = read_csv(untimed, {.rate_hz = 60});
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->rate_hz, 60.0);
  EXPECT_TRUE(o->warnings.empty());
  // The option wins over the time column, with a warning.
  auto w = read_csv(text, {.rate_hz = 250});
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w->rate_hz, 250.0);
  EXPECT_EQ(w->warnings.size(), 1U);
}

TEST(Csv, UnevenTimesAreAWarning) {
  auto r = read_csv("frame,time_s,A_x,A_y,A_z\n1,0,1,2,3\n2,0.01,1,2,3\n3,0.05,1,2,3\n");
  ASSERT_TRUE(r.ok()) << r.err().describe();
  EXPECT_EQ(r->rate_hz, 40.0);
  ASSERT_EQ(r->warnings.size(), 1U);
  EXPECT_NE(r->warnings[0].find("not uniform"), std::string::npos) << r->warnings[0];
}

void expect_error(const std::string& text, const std::string& needle) {
  auto r = read_csv(text);
  ASSERT_FALSE(r.ok()) << "expected an error mentioning '" << needle << "' for:\n" << text;
  EXPECT_NE(r.err().message.find(needle), std::string::npos) << r.err().describe();
  EXPECT_LE(r.err().offset, text.size());
}

TEST(Csv, BrokenInputNamesTheLine) {
  const std::string head = "frame,time_s,A_x,A_y,A_z\n";
  expect_error("", "empty input");
  expect_error("\n\n", "empty input");
  expect_error("x,y,z\n", "CSV line 1: the header must start with the columns frame,time_s");
  expect_error("frame,time_s,A_x,A_y\n", "CSV line 1: the header has 2 columns");
  expect_error("frame,time_s,A_x,B_y,A_z\n", "CSV line 1: columns 3 to 5");
  expect_error(head + "1,0,1,2,3\n2,0.1,1,2\n", "CSV line 3: 4 fields, but the header has 5");
  expect_error(head + "1,0,1,2,3\n2,0.1,1,2,3,4\n", "CSV line 3: 6 fields");
  expect_error(head + "1,0,1,2,3\n2,0.1,1,two,3\n", "CSV line 3: column 4 (A_y): 'two' is not a number");
  expect_error(head + "1,0,1,2,3\n2,0.1,1,inf,3\n", "is not a finite number");
  expect_error(head + "1,0,1,2,3\n2,0,1,2,3\n", "CSV line 3: time_s 0 is not after the previous row's 0");
  expect_error(head + "1,0.1,1,2,3\n2,0.05,1,2,3\n", "time must increase");
  expect_error(head + "1,0,1,2,3\n2,,1,2,3\n", "CSV line 3: time_s is empty");
  expect_error(head + "1,,1,2,3\n2,0.1,1,2,3\n", "CSV line 3: time_s is set");
  expect_error(head + "1,0,1,2,3\n3,0.1,1,2,3\n", "CSV line 3: frame 3 does not follow frame 1");
  expect_error(head + "1.5,0,1,2,3\n", "CSV line 2: frame '1.5' is not an integer");
  expect_error(head + "1,0,1,,3\n", "CSV line 2: marker 'A' has 2 of its 3 coordinates");
  expect_error(head + "1,0,\"1,2,3\n", "CSV line 2: a quoted field never ends");
  expect_error(head + "1,0,\"1\"x,2,3\n", "text after the closing quote");
  expect_error(head + "1,0,1\"2,2,3\n", "a quote inside the unquoted field");
  // Line numbers count the physical lines of a quoted label that spans two.
  expect_error("frame,time_s,\"a\nb_x\",\"a\nb_y\",\"a\nb_z\"\n1,0,1,2,x\n", "CSV line 5:");
}

TEST(Csv, BlankLinesAndAHeaderAloneAreFine) {
  auto r = read_csv("frame,time_s,A_x,A_y,A_z\n\n1,0,1,2,3\n\n2,0.5,,,\n\n");
  ASSERT_TRUE(r.ok()) << r.err().describe();
  EXPECT_EQ(r->frames, 2U);
  EXPECT_EQ(r->rate_hz, 2.0);
  auto h = read_csv("frame,time_s,A_x,A_y,A_z\n");
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->frames, 0U);
  EXPECT_EQ(h->labels, (std::vector<std::string>{"A"}));
}

TEST(Csv, EveryPrefixIsAnErrorOrAConsistentTrajectory) {
  const std::string text =
      "frame,time_s,\"L,1_x\",\"L,1_y\",\"L,1_z\",B_x,B_y,B_z\r\n1,0,1.5,2,3,,,\r\n2,0.01,1,2,3,4,5,6\r\n";
  for (std::size_t n = 0; n <= text.size(); ++n) {
    auto r = read_csv(std::string_view(text).substr(0, n));
    if (r.ok()) {
      EXPECT_EQ(r->valid.size(), r->frames * r->marker_count()) << n;
      EXPECT_EQ(r->positions_mm.size(), r->valid.size()) << n;
    } else {
      EXPECT_FALSE(r.err().message.empty()) << n;
    }
  }
}

}  // namespace
