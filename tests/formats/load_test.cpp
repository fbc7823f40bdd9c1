// The file helper: dispatch by extension, errors that name the file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>

#include "knotstream/formats/load.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using knotstream::formats::load_recording;
using knotstream::formats::save_recording;

fs::path temp_dir() {
  auto d = fs::temp_directory_path() / ("knotstream_formats_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TEST(Load, ConvertsBetweenAllFormats) {
  KNOTSTREAM_REQUIRE_CORPUS();
  auto t = load_recording(knotstream::test::corpus_file("Capture0002.c3d"));
  ASSERT_TRUE(t.ok()) << t.err().describe();
  const auto dir = temp_dir();
  for (const char* ext : {".c3d", ".TRC", ".csv"}) {
    const auto out = dir / (std::string("capture") + ext);
    auto s = save_recording(*t, out);
    ASSERT_TRUE(s.ok()) << s.err().describe();
    ASSERT_GT(fs::file_size(out), 1000U);
    auto back = load_recording(out);
    ASSERT_TRUE(back.ok()) << back.err().describe();
    EXPECT_EQ(back->frames, t->frames);
    EXPECT_EQ(back->labels, t->labels);
    EXPECT_EQ(back->rate_hz, t->rate_hz);
    EXPECT_EQ(back->valid, t->valid);
    for (std::size_t i = 0; i < t->valid.size(); ++i) {
      if (t->valid[i]) {
        ASSERT_EQ(back->positions_mm[i], t->positions_mm[i]) << ext << " sample " << i;
      }
    }
  }
  fs::remove_all(dir);
}

TEST(Load, ErrorsNameTheFile) {
  auto missing = load_recording("/nonexistent/x.c3d");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.err().message.find("/nonexistent/x.c3d"), std::string::npos);
  auto ext = load_recording("notes.txt");
  ASSERT_FALSE(ext.ok());
  EXPECT_NE(ext.err().message.find("unsupported extension"), std::string::npos);
  const auto dir = temp_dir();
  const auto bad = dir / "bad.c3d";
  std::ofstream(bad) << "not a c3d";
  auto r = load_recording(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.err().message.find(bad.string()), std::string::npos);
  EXPECT_NE(r.err().offset, knotstream::error::k_no_offset);
  knotstream::trajectory t;
  EXPECT_FALSE(save_recording(t, dir / "x.json").ok());
  fs::remove_all(dir);
}

}  // namespace
