// The recording file: written, read back, cut short at every byte, corrupted.
#include <gtest/gtest.h>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/compact.hpp"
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

// Version 1 files (spec §7): each record is in the file as soon as it is appended.
written write(const std::vector<message>& session, bool with_index) {
  written w;
  recording_writer writer(recording_options{.version = 1});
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
  // (A version 1 file; the version 2 header is the same 16 bytes with version 2.)
  const auto w = write(test::make_session(9, 2, 1), false);
  auto wrong_magic = w.file;
  wrong_magic[0] = 'X';
  EXPECT_TRUE(read_recording(wrong_magic).failure);
  auto wrong_crc = w.file;
  wrong_crc[13] ^= 1;
  EXPECT_TRUE(read_recording(wrong_crc).failure);
  // A later version (with a correct header CRC) is refused.
  std::vector<std::uint8_t> v2 = test::hex("4b 4e 53 54 52 45 43 00 03 00 00 00");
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
  recording_writer writer(recording_options{.version = 1});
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

// ---- version 2 (spec §9.5): blocks of compact records ------------------------------------------

// True when the block at `offset` starts with a SYNC that has a state (a seek point: a SYNC with
// a state names its seq, epoch and frame, so a reader can enter the file there).
bool block_starts_with_a_sync_with_state(const std::vector<std::uint8_t>& file, std::uint64_t offset) {
  // The block's length prefix, then the first record's type byte.
  std::size_t at = offset;
  while (file[at] & 0x80) ++at;
  ++at;
  return (file[at] & 0x7F) == static_cast<std::uint8_t>(record_type::sync) && file[at + 1] != 0;
}

struct written_v2 {
  std::vector<std::uint8_t> file;
  std::vector<message> records;  // what a reader must give back (bare SYNCs without their state)
  std::vector<index_entry> sync_points;
};

written_v2 write_v2(const std::vector<message>& session, recording_options o, bool with_index) {
  written_v2 w;
  recording_writer writer(o);
  writer.begin(w.file);
  for (const auto& m : session) {
    auto ok = writer.append(m, w.file);
    EXPECT_TRUE(ok.ok()) << ok.err().describe();
    w.records.push_back(m);
  }
  if (with_index) {
    EXPECT_TRUE(writer.finish(w.file).ok());
    w.records.emplace_back(index{writer.sync_points()});
  } else {
    writer.flush(w.file);
  }
  EXPECT_EQ(writer.size(), w.file.size());
  EXPECT_EQ(writer.pending_bytes(), 0u);
  w.sync_points = writer.sync_points();
  return w;
}

// A record equals what was written, but for a SYNC written bare (its state left out).
bool same_record(const message& read, const message& written) {
  if (const auto* y = std::get_if<sync>(&read); y && y->state.empty()) {
    const auto* x = std::get_if<sync>(&written);
    return x != nullptr && x->seq == y->seq && x->epoch == y->epoch && x->frame == y->frame;
  }
  return read == written;
}

TEST(RecordingV2, WriteThenReadGivesEveryRecord) {
  const auto session = test::make_session(5, 300, 8);
  const auto w = write_v2(session, {}, true);
  const auto c = read_recording(w.file);
  ASSERT_FALSE(c.failure) << c.failure->describe();
  EXPECT_EQ(c.discarded_bytes, 0u);
  ASSERT_EQ(c.records.size(), w.records.size());
  std::size_t bare = 0;
  for (std::size_t i = 0; i < w.records.size(); ++i) {
    EXPECT_TRUE(same_record(c.records[i].body, w.records[i])) << i;
    if (const auto* y = std::get_if<sync>(&c.records[i].body); y && y->state.empty()) ++bare;
  }
  // The random session's SYNCs come every few batches: most are inside the seek interval.
  EXPECT_GT(bare, 0u);
  // Every SYNC that kept its state starts a block, and the INDEX and the reader agree on where.
  const auto& idx = std::get<index>(c.records.back().body);
  EXPECT_EQ(c.sync_points, idx.entries);
  EXPECT_EQ(idx.entries, w.sync_points);
  ASSERT_FALSE(idx.entries.empty());
  for (const auto& e : idx.entries) {
    const auto from_block = block_starts_with_a_sync_with_state(w.file, e.offset);
    EXPECT_TRUE(from_block) << "no SYNC with a state first in the block at " << e.offset;
  }
}

TEST(RecordingV2, ASessionCostsItsPayloadAndAFewBytesARecord) {
  const auto session = test::make_session(11, 400, 16, false);
  std::uint64_t payload = 0, knots_records = 0;
  for (const auto& m : session) {
    if (const auto* k = std::get_if<knots>(&m)) {
      payload += k->payload.size();
      ++knots_records;
    }
  }
  const auto v1 = write(session, false);
  const auto v2 = write_v2(session, {}, false);
  // Version 1 frames each KNOTS with 44 bytes; version 2 with its type, length and frame count
  // (and its first frame only after a jump), plus the blocks' lengths and CRCs.
  EXPECT_LT(v2.file.size(), v1.file.size());
  EXPECT_LE(v2.file.size(), payload + 8 * knots_records + 4000) << "payload " << payload;
}

TEST(RecordingV2, TruncatedAtEveryOffsetReadsUpToTheLastCompleteBlock) {
  const auto session = test::make_session(6, 40, 2);
  recording_options o;
  o.block_bytes = 96;  // many blocks
  const auto w = write_v2(session, o, true);
  const auto whole = read_recording(w.file);
  ASSERT_FALSE(whole.failure);
  ASSERT_LT(w.file.size(), 40000u);
  std::uint64_t last_complete = 0;
  std::size_t blocks = 0;
  for (std::size_t cut = 0; cut <= w.file.size(); ++cut) {
    recording_reader reader;
    std::vector<record> got;
    (void)reader.feed(std::span(w.file).first(cut), got);
    ASSERT_FALSE(reader.failure()) << "cut " << cut << ": " << reader.failure()->describe();
    ASSERT_LE(got.size(), whole.records.size());
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(got[i] == whole.records[i]) << "cut " << cut;
    ASSERT_EQ(reader.discarded_bytes(), cut - reader.complete_offset()) << "cut " << cut;
    ASSERT_GE(reader.complete_offset(), last_complete);
    if (reader.complete_offset() != last_complete) ++blocks;
    last_complete = reader.complete_offset();
  }
  EXPECT_EQ(last_complete, w.file.size());
  EXPECT_GT(blocks, 10u);
}

TEST(RecordingV2, ChunkedReadingEqualsWholeReading) {
  const auto w = write_v2(test::make_session(7, 100, 4), {}, false);
  const auto whole = read_recording(w.file);
  for (std::size_t chunk : {std::size_t(1), std::size_t(3), std::size_t(17), std::size_t(4096)}) {
    recording_reader reader;
    std::vector<record> out;
    for (std::size_t at = 0; at < w.file.size(); at += chunk)
      (void)reader.feed(std::span(w.file).subspan(at, std::min(chunk, w.file.size() - at)), out);
    EXPECT_FALSE(reader.failure());
    EXPECT_EQ(reader.discarded_bytes(), 0u);
    EXPECT_EQ(out, whole.records);
    EXPECT_EQ(reader.complete_offset(), w.file.size());
  }
}

TEST(RecordingV2, CorruptionStopsReadingAtTheBlockAndKeepsTheBlocksBefore) {
  recording_options o;
  o.block_bytes = 256;
  const auto w = write_v2(test::make_session(8, 60, 2), o, false);
  // Find the block boundaries by reading byte by byte.
  recording_reader probe;
  std::vector<record> tmp;
  std::vector<std::uint64_t> ends;
  for (std::size_t i = 0; i < w.file.size(); ++i) {
    (void)probe.feed(std::span(w.file).subspan(i, 1), tmp);
    if (ends.empty() || probe.complete_offset() != ends.back()) ends.push_back(probe.complete_offset());
  }
  ASSERT_GE(ends.size(), 4u);
  auto bad = w.file;
  bad[ends[2] + 5] ^= 0x40;  // inside the third block
  recording_reader reader;
  std::vector<record> got;
  (void)reader.feed(bad, got);
  ASSERT_TRUE(reader.failure());
  EXPECT_EQ(reader.complete_offset(), ends[2]);
  EXPECT_EQ(reader.discarded_bytes(), bad.size() - ends[2]);
  EXPECT_GE(reader.failure()->offset, ends[2]);
  recording_reader upto;
  std::vector<record> expected;
  (void)upto.feed(std::span(w.file).first(ends[2]), expected);
  EXPECT_EQ(got, expected);
}

// A block with a good CRC but an invalid record: none of its records are returned, like a block
// with a bad CRC (§9.5), so the records agree with complete_offset() and state().
TEST(RecordingV2, AnInvalidRecordDropsItsWholeBlock) {
  const auto w = write_v2(test::make_session(9, 20, 2), {}, false);
  const auto good = read_recording(w.file);
  ASSERT_FALSE(good.failure);
  // One more block: a valid record (a STATS, which needs no session state), then a PING, which a
  // recording may not hold.
  std::vector<std::uint8_t> stats_body;
  ASSERT_TRUE(encode_compact_body(stats{{{"frames_in", 1}}}, {}, {}, stats_body).ok());
  std::vector<std::uint8_t> block_records{static_cast<std::uint8_t>(record_type::stats),
                                          static_cast<std::uint8_t>(stats_body.size())};
  ASSERT_LT(stats_body.size(), 0x80u);
  block_records.insert(block_records.end(), stats_body.begin(), stats_body.end());
  block_records.push_back(static_cast<std::uint8_t>(record_type::ping));
  block_records.push_back(0);
  auto bad = w.file;
  const std::size_t start = bad.size();
  ASSERT_LT(block_records.size(), 0x80u);
  bad.push_back(static_cast<std::uint8_t>(block_records.size()));
  bad.insert(bad.end(), block_records.begin(), block_records.end());
  const std::uint32_t crc = crc32c(std::span<const std::uint8_t>(bad.data() + start, bad.size() - start));
  for (int i = 0; i < 4; ++i) bad.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));

  recording_reader reader;
  std::vector<record> got;
  std::vector<std::uint64_t> sizes;
  (void)reader.feed(bad, got, &sizes);
  ASSERT_TRUE(reader.failure());
  EXPECT_EQ(reader.complete_offset(), w.file.size());
  EXPECT_EQ(got, good.records);
  EXPECT_EQ(sizes.size(), got.size());
  EXPECT_EQ(read_recording(bad).records, good.records);
}

TEST(RecordingV2, ResumedFileReadsAsTheUninterruptedOne) {
  const auto session = test::make_session(12, 200, 3);
  const auto full = write_v2(session, {}, false);
  const auto expected = read_recording(full.file).records;
  for (std::size_t cut : {full.file.size() / 3, full.file.size() / 2, full.file.size() - 7}) {
    // A writer killed after `cut` bytes: read what is complete, continue from the next record.
    recording_reader reader;
    std::vector<record> got;
    (void)reader.feed(std::span(full.file).first(cut), got);
    ASSERT_FALSE(reader.failure());
    auto file = std::vector<std::uint8_t>(full.file.begin(), full.file.begin() + std::ptrdiff_t(reader.complete_offset()));
    recording_writer writer;
    writer.resume(reader.position());
    for (std::size_t i = got.size(); i < session.size(); ++i) ASSERT_TRUE(writer.append(session[i], file).ok()) << i;
    writer.flush(file);
    const auto c = read_recording(file);
    ASSERT_FALSE(c.failure) << c.failure->describe();
    ASSERT_EQ(c.records.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_TRUE(same_record(c.records[i].body, session[i])) << i;
  }
}

TEST(RecordingV2, CarriedGapsComeBackAsGapRecords) {
  descriptor d;
  d.seq = 10;
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 500;
  d.labels = {"A", "B", "C"};
  const std::vector<message> session = {
      d,
      knots{11, 1, 500, 510, {1, 2, 3}},
      gap{12, 1, 2, 480, 505},
      gap{13, 1, 0, 509, 512},
      knots{14, 1, 510, 520, {4}},
      gap{15, 1, 1, 200, 201},
      end{16, end_reason::source_ended, 20, 0, 2, 4},
  };
  const auto w = write_v2(session, {}, false);
  const auto c = read_recording(w.file);
  ASSERT_FALSE(c.failure) << c.failure->describe();
  ASSERT_EQ(c.records.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) EXPECT_TRUE(c.records[i].body == session[i]) << i;
}

// Many short occlusions (a marker set seen every other frame): 50 carried GAPs in one KNOTS are
// packed (§9.4), far smaller than 3 bytes each, and come back as the same records in order.
TEST(RecordingV2, ManyCarriedGapsArePackedAndComeBackTheSame) {
  descriptor d;
  d.seq = 10;
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 100;
  for (int c = 0; c < 10; ++c) d.labels.push_back("M" + std::to_string(c));
  std::vector<message> session = {d, knots{11, 1, 100, 110, {1, 2, 3, 4}}};
  std::uint64_t seq = 12;
  for (std::uint16_t c = 0; c < 10; ++c)
    for (std::uint64_t g = 0; g < 5; ++g) {
      const std::uint64_t f = 100 + 2 * g + c % 2;
      session.push_back(gap{seq++, 1, c, f, f + 1});
    }
  session.push_back(end{seq, end_reason::source_ended, 10, 0, 1, 4});
  const auto w = write_v2(session, {}, false);
  const auto c = read_recording(w.file);
  ASSERT_FALSE(c.failure) << c.failure->describe();
  ASSERT_EQ(c.records.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) EXPECT_TRUE(c.records[i].body == session[i]) << i;
  // The same session with a tenth of the GAPs (5: not packed) costs 3 bytes a GAP; 50 packed
  // cost less than one byte each.
  std::vector<message> few(session.begin(), session.begin() + 7);
  few.push_back(end{17, end_reason::source_ended, 10, 0, 1, 4});
  const auto w5 = write_v2(few, {}, false);
  EXPECT_LT(w.file.size(), w5.file.size() + 45) << "50 GAPs: " << w.file.size() << " B, 5: " << w5.file.size() << " B";
}

TEST(RecordingV2, WriterRefusesWhatItCannotWrite) {
  recording_writer writer;
  std::vector<std::uint8_t> out;
  writer.begin(out);
  descriptor d;
  d.seq = 1;
  d.epoch = 1;
  d.rate_hz = 100;
  d.labels = {"A"};
  ASSERT_TRUE(writer.append(d, out).ok());
  // A type beyond 127 does not fit version 2's type byte.
  EXPECT_FALSE(writer.append(unknown_record{0x5555, {1}}, out).ok());
  EXPECT_TRUE(writer.append(unknown_record{0x55, {1}}, out).ok());
  // A SYNC without its state where the reader would need one (after a SKIP).
  ASSERT_TRUE(writer.append(skip{2, 5, skip_reason::live_policy}, out).ok());
  EXPECT_FALSE(writer.append(sync{5, 1, 0, {}}, out).ok());
  EXPECT_TRUE(writer.append(sync{5, 1, 0, {7, 7}}, out).ok());
  writer.flush(out);
  const auto c = read_recording(out);
  EXPECT_FALSE(c.failure);
  EXPECT_EQ(c.records.size(), 4u);
}

TEST(RecordingV2, ReadsVersion1FilesAsBefore) {
  const auto session = test::make_session(13, 50, 3);
  const auto v1 = write(session, true);
  const auto c = read_recording(v1.file);
  ASSERT_FALSE(c.failure);
  ASSERT_EQ(c.records.size(), v1.records.size());
  recording_reader reader;
  std::vector<record> got;
  (void)reader.feed(v1.file, got);
  EXPECT_EQ(reader.version(), 1);
}

// ---- version 2: a damaged block length (spec §9.5) ---------------------------------------------

// The offsets where the blocks of a version 2 file end (complete_offset() growing byte by byte).
std::vector<std::uint64_t> block_ends(const std::vector<std::uint8_t>& file) {
  recording_reader probe;
  std::vector<record> tmp;
  std::vector<std::uint64_t> ends;
  for (std::size_t i = 0; i < file.size(); ++i) {
    (void)probe.feed(std::span(file).subspan(i, 1), tmp);
    if (ends.empty() || probe.complete_offset() != ends.back()) ends.push_back(probe.complete_offset());
  }
  return ends;
}

// Damage the length of the block at `start` (a two-byte varint) into running past the end.
std::vector<std::uint8_t> length_past_end(std::vector<std::uint8_t> file, std::uint64_t start) {
  EXPECT_TRUE((file[start] & 0x80) != 0 && (file[start + 1] & 0x80) == 0) << "a two-byte length";
  file[start + 1] |= 0x40;  // + 8 192 bytes
  return file;
}

TEST(RecordingV2, ALengthDamagedPastTheEndIsDamageWhenBlocksFollow) {
  recording_options o;
  o.block_bytes = 200;  // two-byte lengths, many blocks
  const auto w = write_v2(test::make_session(14, 60, 2), o, true);
  const auto ends = block_ends(w.file);
  ASSERT_GE(ends.size(), 6u);
  ASSERT_LT(w.file.size(), ends[2] + 8192) << "the damaged length must run past the end";
  const auto bad = length_past_end(w.file, ends[2]);  // the third block

  // Only the whole file tells: fed, the damaged block waits for bytes like a cut one.
  recording_reader reader;
  std::vector<record> got;
  for (std::size_t at = 0; at < bad.size(); at += 100)
    (void)reader.feed(std::span(bad).subspan(at, std::min<std::size_t>(100, bad.size() - at)), got);
  EXPECT_FALSE(reader.failure());
  const auto& failure = reader.finish();
  ASSERT_TRUE(failure);
  EXPECT_NE(failure->message.find("damaged"), std::string::npos) << failure->describe();
  EXPECT_EQ(failure->offset, ends[2]);
  EXPECT_EQ(reader.complete_offset(), ends[2]);
  EXPECT_EQ(reader.discarded_bytes(), bad.size() - ends[2]);
  recording_reader upto;
  std::vector<record> expected;
  (void)upto.feed(std::span(w.file).first(ends[2]), expected);
  EXPECT_EQ(got, expected);

  const auto whole = read_recording(bad);
  ASSERT_TRUE(whole.failure);
  EXPECT_EQ(whole.failure->offset, ends[2]);
  EXPECT_EQ(whole.records, expected);
  EXPECT_EQ(whole.discarded_bytes, bad.size() - ends[2]);
}

TEST(RecordingV2, ACutIsNeverDamage) {
  recording_options o;
  o.block_bytes = 96;
  const auto w = write_v2(test::make_session(15, 40, 2), o, true);
  std::size_t cut_in_a_block = 0;
  for (std::size_t cut = k_file_header_size; cut <= w.file.size(); ++cut) {
    const auto c = read_recording(std::span(w.file).first(cut));
    ASSERT_FALSE(c.failure) << "cut " << cut << ": " << c.failure->describe();
    if (c.discarded_bytes > 0) ++cut_in_a_block;
  }
  EXPECT_GT(cut_in_a_block, w.file.size() / 2);
}

// The last block's length damaged past the end leaves nothing after it to tell by: a cut.
TEST(RecordingV2, ALengthDamagedPastTheEndOfTheLastBlockReadsAsACut) {
  recording_options o;
  o.block_bytes = 200;
  const auto w = write_v2(test::make_session(16, 60, 2), o, false);
  const auto ends = block_ends(w.file);
  ASSERT_GE(ends.size(), 3u);
  const auto last = ends[ends.size() - 2];
  ASSERT_NE(w.file[last] & 0x80, 0) << "the last block has a two-byte length";
  const auto c = read_recording(length_past_end(w.file, last));
  EXPECT_FALSE(c.failure);
  EXPECT_EQ(c.discarded_bytes, w.file.size() - last);
}

}  // namespace
}  // namespace knotstream::protocol
