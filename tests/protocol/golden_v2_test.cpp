// Golden bytes of a version 2 recording (docs/protocol.md §9), written by hand from the spec:
// every compact body field by field, the blocks' CRCs computed with a separate bitwise
// CRC-32C (not the library's table). The same file is docs/test-vectors/records-v2.ksr. These
// vectors pin version 2: they must never change.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "knotstream/protocol/recording.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

using test::hex;

constexpr const char* k_header = "4b 4e 53 54 52 45 43 00 | 02 00 | 00 00 | d6 a7 98 9c";
constexpr const char* k_block1 =
    "64"                                                     // block: 100 bytes of records
    " 10 38 | 05 | 00 01 02 03 04 05 06 07 08 09 0a 0b 0c 0d 0e 0f | 01 | 00 00 00 00 00 00 59 40"
    "   | f4 01 | 00 00 00 00 00 00 14 40 | 01 | 03 64 65 76 | 00"  // DESCRIPTOR seq 5 ... serial ""
    "   | 02 00 | 00 04 4c 41 53 49 | 04 01 53 | aa bb cc"        // 2 labels, plain, front-coded
    " 11 04 | 28 | 01 02 03"                                   // KNOTS seq 6 [244, 254)
    " 11 06 | 2a | 01 | 01 03 0c | 04"                         // KNOTS seq 7 [254, 264) + GAP seq 8
    " 12 00"                                                   // SYNC seq 9, bare
    " 14 04 | 88 02 03 | 02"                                   // DROP seq 10 [264, 267) counter_jump
    " 16 07 | 8b 02 | e8 07 | 09 | 02 | 64"                    // TIME seq 11
    " 17 04 | 02 | 8a 02 | 78"                                 // DEVICE_EVENT seq 12 "x"
    " 15 03 | 0d 02 | 01"                                      // SKIP [13, 15) live_policy
    " | 0c 99 16 a5";                                          // CRC-32C
constexpr const char* k_block2 =
    "0f"
    " 12 05 | 0f | 01 | 8e 02 | ee"                            // SYNC seq 15 frame 270, with state
    " 0a 06 | 10 | 02 | 14 03 02 04"                           // END seq 16
    " | 36 09 a9 aa";

std::vector<message> golden_session() {
  session_id sid{};
  for (std::size_t i = 0; i < sid.size(); ++i) sid[i] = static_cast<std::uint8_t>(i);
  descriptor d;
  d.seq = 5;
  d.session = sid;
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 244;
  d.error_bound_mm = 5;
  d.device_model = "dev";
  d.labels = {"LASI", "LASIS"};
  d.codec_descriptor = {0xaa, 0xbb, 0xcc};
  return {d,
          knots{6, 1, 244, 254, {1, 2, 3}},
          knots{7, 1, 254, 264, {4}},
          gap{8, 1, 1, 250, 262},
          sync{9, 1, 264, {0xee}},
          drop{10, 264, 267, drop_reason::counter_jump},
          time_sync{11, 267, 1000, -5, 1, 100},
          device_event{12, device_event_kind::disconnected, 266, "x"},
          skip{13, 15, skip_reason::live_policy},
          sync{15, 1, 270, {0xee}},
          end{16, end_reason::source_ended, 20, 3, 2, 4}};
}

std::vector<std::uint8_t> golden_file() {
  auto f = hex(k_header);
  for (const char* b : {k_block1, k_block2}) {
    const auto x = hex(b);
    f.insert(f.end(), x.begin(), x.end());
  }
  return f;
}

TEST(GoldenV2, WriterProducesTheSpecifiedBytes) {
  recording_writer w;
  std::vector<std::uint8_t> out;
  w.begin(out);
  for (const auto& m : golden_session()) ASSERT_TRUE(w.append(m, out).ok());
  w.flush(out);
  EXPECT_EQ(out, golden_file());
}

TEST(GoldenV2, ReaderGivesTheRecordsBack) {
  const auto c = read_recording(golden_file());
  ASSERT_FALSE(c.failure) << c.failure->describe();
  const auto want = golden_session();
  ASSERT_EQ(c.records.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    auto expect = want[i];
    if (i == 4) std::get<sync>(expect).state.clear();  // written bare
    EXPECT_TRUE(c.records[i].body == expect) << i;
  }
  // The SYNC with a state is the file's seek point: the second block's offset.
  ASSERT_EQ(c.sync_points.size(), 1u);
  EXPECT_EQ(c.sync_points[0], (index_entry{15, 270, 16 + hex(k_block1).size()}));
}

TEST(GoldenV2, TheDocsTestVectorIsThisFile) {
  std::ifstream in(std::string(KNOTSTREAM_SOURCE_DIR) + "/docs/test-vectors/records-v2.ksr", std::ios::binary);
  ASSERT_TRUE(in) << "docs/test-vectors/records-v2.ksr is missing";
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(file, golden_file());
}

TEST(GoldenV2, FileHeaderOfEachVersion) {
  std::vector<std::uint8_t> v1, v2;
  encode_file_header(v1, 1);
  encode_file_header(v2, 2);
  EXPECT_EQ(v1, hex("4b 4e 53 54 52 45 43 00 | 01 00 | 00 00 | ef 2e ba fe"));
  EXPECT_EQ(v2, hex(k_header));
  EXPECT_EQ(*check_file_header(v1), 1);
  EXPECT_EQ(*check_file_header(v2), 2);
}

}  // namespace
}  // namespace knotstream::protocol
