// The version 2 seeds of the protocol fuzzers (fuzz/protocol/make_corpus.cpp) are what their names
// say, so the fuzzers start from inputs that reach the version 2 parsers: whole recordings with
// bare SYNCs and carried GAPs, cut ones, damaged blocks, and wire records after a version 2
// WELCOME.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::protocol {
namespace {

const std::filesystem::path k_corpus = std::filesystem::path(KNOTSTREAM_SOURCE_DIR) / "fuzz/protocol/corpus";

std::vector<std::uint8_t> seed(const std::string& name) {
  std::ifstream in(k_corpus / name, std::ios::binary);
  EXPECT_TRUE(in) << name;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct read_file {
  std::vector<record> records;
  std::vector<std::uint64_t> sizes;
  std::optional<error> failure;
  std::uint64_t discarded = 0;
  std::uint16_t version = 0;
};

read_file read(const std::string& name) {
  const auto bytes = seed(name);
  recording_reader reader;
  read_file r;
  (void)reader.feed(bytes, r.records, &r.sizes);
  r.failure = reader.finish();
  r.discarded = reader.discarded_bytes();
  r.version = reader.version();
  return r;
}

TEST(FuzzSeeds, Version2RecordingsHoldBareSyncsAndCarriedGaps) {
  for (int n = 1; n <= 3; ++n) {
    const auto r = read("recording/v2_session_" + std::to_string(n));
    EXPECT_EQ(r.version, 2);
    EXPECT_FALSE(r.failure) << r.failure->describe();
    EXPECT_EQ(r.discarded, 0u);
    std::size_t bare = 0, with_state = 0, carried = 0;
    for (std::size_t i = 0; i < r.records.size(); ++i) {
      if (const auto* y = std::get_if<sync>(&r.records[i].body)) ++(y->state.empty() ? bare : with_state);
      // A carried GAP is given a share (at most 3 bytes) of its KNOTS record; one of its own
      // takes its type, length and three fields.
      if (std::holds_alternative<gap>(r.records[i].body) && r.sizes[i] <= 3) ++carried;
    }
    EXPECT_GT(bare, 0u) << n;
    EXPECT_GT(with_state, 1u) << n << ": seek points";
    EXPECT_GT(carried, 0u) << n;
    EXPECT_TRUE(std::holds_alternative<index>(r.records.back().body));
  }
}

TEST(FuzzSeeds, BrokenVersion2RecordingsAreCutOrDamagedAsNamed) {
  for (int n = 1; n <= 3; ++n) {
    const std::string i = std::to_string(n);
    const auto whole = read("recording/v2_session_" + i);
    const auto cut = read("recording/v2_truncated_" + i);
    EXPECT_FALSE(cut.failure);
    EXPECT_GT(cut.discarded, 0u);
    EXPECT_LT(cut.records.size(), whole.records.size());
    for (const char* damaged : {"v2_corrupt_", "v2_length_smaller_", "v2_length_past_end_"}) {
      const auto r = read(std::string("recording/") + damaged + i);
      ASSERT_TRUE(r.failure) << damaged << i;
      EXPECT_GT(r.discarded, 0u);
    }
    const auto past = read("recording/v2_length_past_end_" + i);
    EXPECT_NE(past.failure->message.find("damaged"), std::string::npos) << past.failure->describe();
  }
}

// As the stream fuzzer reads them: mode byte 0 (preamble, session rules), following the WELCOME.
std::pair<std::vector<record>, std::optional<error>> read_stream(const std::string& name, bool compact_from_start) {
  const auto bytes = seed(name);
  decoder_options o;
  o.expect_preamble = !compact_from_start;
  o.validate_session = !compact_from_start;
  o.follow_welcome = true;
  record_decoder d(o);
  if (compact_from_start) d.set_record_version(2);
  std::vector<record> out;
  (void)d.feed(std::span(bytes).subspan(1), out);
  return {out, d.failure()};
}

TEST(FuzzSeeds, Version2WireSeedsFollowAVersion2Welcome) {
  for (int n = 1; n <= 3; ++n) {
    const std::string i = std::to_string(n);
    EXPECT_EQ(seed("stream/v2_welcome_session_" + i).front() & 3, 0) << "preamble and session rules";
    const auto [records, failure] = read_stream("stream/v2_welcome_session_" + i, false);
    EXPECT_FALSE(failure) << failure->describe();
    ASSERT_GT(records.size(), 4u);
    const auto* w = std::get_if<welcome>(&records[1].body);
    ASSERT_NE(w, nullptr);
    EXPECT_EQ(w->version, 2);
    std::size_t bare = 0;
    for (const auto& r : records)
      if (const auto* y = std::get_if<sync>(&r.body); y && y->state.empty()) ++bare;
    EXPECT_GT(bare, 0u);
    EXPECT_TRUE(std::holds_alternative<ping>(records.back().body));
    EXPECT_TRUE(read_stream("stream/v2_welcome_corrupt_" + i, false).second);
  }
  const auto [records, failure] = read_stream("stream/v2_records_small", true);
  EXPECT_EQ(seed("stream/v2_records_small").front() >> 3, 31) << "version 2 from the start";
  EXPECT_FALSE(failure) << failure->describe();
  EXPECT_TRUE(std::holds_alternative<end>(records.back().body));
}

}  // namespace
}  // namespace knotstream::protocol
