// The recording file: written, read back, cut short at every byte, corrupted.
#include <gtest/gtest.h>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "knotstream/protocol/recording.hpp"
#include "session_builder.hpp"
#include "test_helpers.hpp"

namespace knotstream::protocol {
namespace {

struct written {
  std::vector<std::uint8_t> file;
  std::vector<std::uint64_t> ends;  // file offset after each record
  std::vector<message> records;
};

written write(const std::vector<message>& session, bool with_index) {
  written w;
  recording_writer writer;
  writer.begin(w.file);
  for (const auto& m : session) {
    auto ok = writer.append(m, w.file);
    EXPECT_TRUE(ok.ok()) << ok.err().describe();
    EXPECT_EQ(writer.size(), w.file.size());
    w.ends.push_back(w.file.size());
    w.records.push_back(m);
  }
  if (with_index) {
    EXPECT_TRUE(writer.finish(w.file).ok());
    w.ends.push_back(w.file.size());
    w.records.emplace_back(index{writer.sync_points()});
  }
  return w;
}

TEST(Recording, WriteThenReadIsIdentical) {
  const auto session = test::make_session(5, 300, 8);
  const auto w = write(session, true);
  const auto c = read_recording(w.file);
  ASSERT_FALSE(c.failure) << c.failure->describe();
  EXPECT_EQ(c.discarded_bytes, 0u);
  ASSERT_EQ(c.records.size(), w.records.size());
  for (std::size_t i = 0; i < w.records.size(); ++i) EXPECT_TRUE(c.records[i].body == w.records[i]) << i;
  // The reader finds the SYNC points the writer indexed, at the same offsets.
  const auto& idx = std::get<index>(c.records.back().body);
  EXPECT_EQ(c.sync_points, idx.entries);
  EXPECT_FALSE(idx.entries.empty());
  for (const auto& e : idx.entries) {
    // Each offset points at a SYNC record.
    const auto tail = read_recording(std::span(w.file).first(16));
    EXPECT_FALSE(tail.failure);
    EXPECT_EQ(w.file[e.offset], 0x12);
    EXPECT_EQ(w.file[e.offset + 1], 0x00);
  }
}

TEST(Recording, TruncatedAtEveryOffsetReadsUpToTheLastCompleteRecord) {
  const auto session = test::make_session(6, 15, 2);
  const auto w = write(session, true);
  ASSERT_LT(w.file.size(), 20000u);
  for (std::size_t cut = 0; cut <= w.file.size(); ++cut) {
    const auto c = read_recording(std::span(w.file).first(cut));
    ASSERT_FALSE(c.failure) << "cut " << cut << ": " << c.failure->describe();
    std::size_t complete = 0;
    std::uint64_t end = cut < k_file_header_size ? 0 : k_file_header_size;
    while (complete < w.ends.size() && w.ends[complete] <= cut) end = w.ends[complete++];
    ASSERT_EQ(c.records.size(), complete) << "cut " << cut;
    for (std::size_t i = 0; i < complete; ++i) ASSERT_TRUE(c.records[i].body == w.records[i]);
    ASSERT_EQ(c.discarded_bytes, cut - end) << "cut " << cut;
  }
}

TEST(Recording, ChunkedReadingEqualsWholeReading) {
  const auto w = write(test::make_session(7, 100, 4), false);
  for (std::size_t chunk : {std::size_t(1), std::size_t(3), std::size_t(17), std::size_t(4096)}) {
    recording_reader reader;
    std::vector<record> out;
    for (std::size_t at = 0; at < w.file.size(); at += chunk)
      (void)reader.feed(std::span(w.file).subspan(at, std::min(chunk, w.file.size() - at)), out);
    EXPECT_FALSE(reader.failure());
    EXPECT_EQ(reader.discarded_bytes(), 0u);
    ASSERT_EQ(out.size(), w.records.size());
    EXPECT_EQ(reader.complete_offset(), w.file.size());
  }
}

TEST(Recording, CorruptionStopsReadingAndKeepsWhatCameBefore) {
  const auto w = write(test::make_session(8, 20, 2), false);
  auto bad = w.file;
  const std::size_t victim = 5;  // corrupt a byte inside record 5
  bad[w.ends[victim - 1] + 10] ^= 0x40;
  const auto c = read_recording(bad);
  ASSERT_TRUE(c.failure);
  EXPECT_EQ(c.records.size(), victim);
  EXPECT_EQ(c.discarded_bytes, bad.size() - w.ends[victim - 1]);
  EXPECT_GE(c.failure->offset, w.ends[victim - 1]);
}

TEST(Recording, HeaderIsChecked) {
  const auto w = write(test::make_session(9, 2, 1), false);
  auto wrong_magic = w.file;
  wrong_magic[0] = 'X';
  EXPECT_TRUE(read_recording(wrong_magic).failure);
  auto wrong_crc = w.file;
  wrong_crc[13] ^= 1;
  EXPECT_TRUE(read_recording(wrong_crc).failure);
  // A later version (with a correct header CRC) is refused.
  std::vector<std::uint8_t> v2 = test::hex("4b 4e 53 54 52 45 43 00 02 00 00 00");
  auto crc = crc32c(v2);
  for (int i = 0; i < 4; ++i) v2.push_back(std::uint8_t(crc >> (8 * i)));
  const auto c = read_recording(v2);
  ASSERT_TRUE(c.failure);
  EXPECT_NE(c.failure->message.find("version"), std::string::npos);
  EXPECT_EQ(c.discarded_bytes, 16u);
}

TEST(Recording, ConnectionRecordsInAFileAreAnError) {
  auto w = write(test::make_session(10, 5, 2), false);
  const auto good_size = w.file.size();
  ASSERT_TRUE(encode(hello{}, w.file).ok());  // a writer refuses this: forge it
  const auto c = read_recording(w.file);
  ASSERT_TRUE(c.failure);
  EXPECT_NE(c.failure->message.find("not allowed"), std::string::npos);
  EXPECT_EQ(c.failure->offset, good_size);
  EXPECT_EQ(c.records.size(), w.records.size());
  EXPECT_EQ(c.discarded_bytes, w.file.size() - good_size);
}

TEST(Recording, WriterRefusesWhatAReaderWouldReject) {
  recording_writer writer;
  std::vector<std::uint8_t> out;
  EXPECT_FALSE(writer.append(ping{1, 1}, out).ok());  // before begin
  writer.begin(out);
  const auto size = out.size();
  EXPECT_FALSE(writer.append(hello{}, out).ok());  // connection record
  EXPECT_FALSE(writer.append(knots{1, 1, 0, 1, {}}, out).ok());  // no descriptor
  EXPECT_EQ(out.size(), size);
  descriptor d;
  d.seq = 1;
  d.epoch = 1;
  d.rate_hz = 100;
  ASSERT_TRUE(writer.append(d, out).ok());
  EXPECT_FALSE(writer.append(knots{3, 1, 0, 1, {}}, out).ok());  // hole without SKIP
  EXPECT_TRUE(writer.append(skip{2, 3, skip_reason::expired}, out).ok());
  EXPECT_TRUE(writer.append(knots{3, 1, 0, 1, {}}, out).ok());
  EXPECT_TRUE(writer.append(unknown_record{0x5555, {1}}, out).ok());
  const auto c = read_recording(out);
  EXPECT_FALSE(c.failure);
  EXPECT_EQ(c.records.size(), 4u);
}

}  // namespace
}  // namespace knotstream::protocol
