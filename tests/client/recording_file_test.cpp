// Recording files on disk: written, read back, continued after a crash mid-record so that the
// result is byte-identical to an uninterrupted recording.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <optional>

#include "knotstream/client/backoff.hpp"
#include "knotstream/client/recorder_stop.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/test/files.hpp"

namespace knotstream::client {
namespace {

namespace proto = knotstream::protocol;
using namespace std::chrono_literals;

std::vector<proto::message> small_session() {
  proto::descriptor d;
  d.seq = 10;
  d.session.fill(3);
  d.epoch = 1;
  d.rate_hz = 120;
  d.labels = {"A", "B", "C"};
  std::vector<proto::message> s{d, proto::sync{11, 1, 0, proto::bytes(40, 1)}};
  std::uint64_t f = 0;
  for (std::uint64_t q = 12; q < 60; ++q) {
    if (q % 10 == 0) {
      s.emplace_back(proto::sync{q, 1, f, proto::bytes(40, std::uint8_t(q))});
    } else {
      s.emplace_back(proto::knots{q, 1, f, f + 3, proto::bytes(std::size_t(q % 7 + 5), std::uint8_t(q))});
      f += 3;
    }
  }
  s.emplace_back(proto::end{60, proto::end_reason::shutdown, f, 0, 40, 400});
  return s;
}

using test::read_bytes;

struct temp_dir {
  std::filesystem::path path = std::filesystem::temp_directory_path() /
                               ("knotstream_client_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  temp_dir() { std::filesystem::create_directories(path); }
  ~temp_dir() { std::filesystem::remove_all(path); }
};

// A record read back equals the one written; a version 2 file writes most SYNCs bare (without
// their state: docs/protocol.md §9.3), which come back with the seq, epoch and frame only.
bool same_record(const proto::message& read, const proto::message& written) {
  if (const auto* y = std::get_if<proto::sync>(&read); y && y->state.empty()) {
    const auto* x = std::get_if<proto::sync>(&written);
    return x != nullptr && x->seq == y->seq && x->epoch == y->epoch && x->frame == y->frame;
  }
  return read == written;
}

std::vector<proto::message> read_all(const std::filesystem::path& file) {
  std::vector<proto::message> got;
  auto s = read_recording_file(file, [&](const proto::record& r) { got.push_back(r.body); });
  EXPECT_TRUE(s.ok());
  return got;
}

TEST(RecordingFile, WriteAndReadBack) {
  for (const std::uint16_t version : {1, 2}) {
    temp_dir dir;
    const auto file = dir.path / "a.ksr";
    recording_file_writer w;
    ASSERT_TRUE(w.create(file, {.version = version}).ok());
    const auto session = small_session();
    for (const auto& m : session) ASSERT_TRUE(w.append(m).ok());
    ASSERT_TRUE(w.flush().ok());
    ASSERT_TRUE(w.close().ok());
    std::vector<proto::message> got;
    auto s = read_recording_file(file, [&](const proto::record& r) { got.push_back(r.body); });
    ASSERT_TRUE(s.ok()) << s.err().describe();
    EXPECT_EQ(s->version, version);
    EXPECT_FALSE(s->corruption);
    EXPECT_EQ(s->discarded_bytes, 0u);
    ASSERT_EQ(got.size(), session.size() + 1);  // + INDEX
    for (std::size_t i = 0; i < session.size(); ++i) EXPECT_TRUE(same_record(got[i], session[i])) << i;
    // Version 1 indexes every SYNC; version 2 its seek points (the session's SYNCs are all
    // within its 10 s seek interval of the first, and in step: all bare).
    EXPECT_EQ(s->sync_points.size(), version == 1 ? 5u : 0u);
    EXPECT_EQ(s->state.last_seq(), 60u);
  }
}

// A recorder killed mid-write leaves a partial record; the restarted recorder continues the
// file from its last complete record and the result equals an uninterrupted recording.
TEST(RecordingFile, ContinuingAfterACrashAtEveryOffsetGivesTheSameFile) {
  temp_dir dir;
  const auto session = small_session();
  const auto reference = dir.path / "reference.ksr";
  {
    recording_file_writer w;
    ASSERT_TRUE(w.create(reference, {.version = 1}).ok());
    for (const auto& m : session) ASSERT_TRUE(w.append(m).ok());
    ASSERT_TRUE(w.close(false).ok());
  }
  const auto expected = read_bytes(reference);
  for (std::size_t cut = 0; cut <= expected.size(); cut += 7) {
    const auto file = dir.path / "cut.ksr";
    {
      std::ofstream out(file, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(expected.data()), std::streamsize(cut));
    }
    recording_file_writer w;
    auto state = w.open_append(file, {.version = 1});
    ASSERT_TRUE(state.ok()) << "cut " << cut << ": " << state.err().describe();
    // What a RESUME would re-send: every session record after the last one in the file.
    const auto last = state->last_seq();
    for (const auto& m : session) {
      const auto seq = proto::session_seq(m);
      if (!last || *seq > *last) {
        ASSERT_TRUE(w.append(m).ok()) << "cut " << cut;
      }
    }
    ASSERT_TRUE(w.close(false).ok());
    ASSERT_EQ(read_bytes(file), expected) << "cut " << cut;
  }
}

// Version 2: a recorder that flushes as it goes (a block per flush) and is killed anywhere
// continues after the last whole block; the file then holds every record once, as read from
// an uninterrupted one.
TEST(RecordingFile, Version2ContinuesAfterTheLastWholeBlockAtEveryOffset) {
  temp_dir dir;
  const auto session = small_session();
  const auto write = [&](recording_file_writer& w, std::optional<std::uint64_t> after) {
    std::size_t n = 0;
    for (const auto& m : session) {
      const auto seq = proto::session_seq(m);
      if (after && *seq <= *after) continue;
      ASSERT_TRUE(w.append(m).ok());
      if (++n % 4 == 0) {
        ASSERT_TRUE(w.flush().ok());
      }
    }
    ASSERT_TRUE(w.close(false).ok());
  };
  const auto reference = dir.path / "reference.ksr";
  {
    recording_file_writer w;
    ASSERT_TRUE(w.create(reference).ok());
    write(w, std::nullopt);
  }
  const auto expected_bytes = read_bytes(reference);
  const auto expected = read_all(reference);
  ASSERT_EQ(expected.size(), session.size());
  std::size_t resumed_mid_file = 0;
  for (std::size_t cut = 0; cut <= expected_bytes.size(); cut += 3) {
    const auto file = dir.path / "cut.ksr";
    std::ofstream(file, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(expected_bytes.data()), std::streamsize(cut));
    recording_file_writer w;
    auto state = w.open_append(file);
    ASSERT_TRUE(state.ok()) << "cut " << cut << ": " << state.err().describe();
    if (state->last_seq()) ++resumed_mid_file;
    write(w, state->last_seq());
    const auto got = read_all(file);
    ASSERT_EQ(got.size(), expected.size()) << "cut " << cut;
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(got[i] == expected[i]) << "cut " << cut << " record " << i;
  }
  EXPECT_GT(resumed_mid_file, 10u);
}

TEST(RecordingFile, CorruptFileIsNotContinued) {
  for (const std::uint16_t version : {1, 2}) {
    temp_dir dir;
    const auto file = dir.path / "bad.ksr";
    {
      recording_file_writer w;
      ASSERT_TRUE(w.create(file, {.version = version}).ok());
      for (const auto& m : small_session()) {
        ASSERT_TRUE(w.append(m).ok());
        ASSERT_TRUE(w.flush().ok());  // version 2: a block per record
      }
      ASSERT_TRUE(w.close().ok());
    }
    auto bytes = read_bytes(file);
    bytes[100] ^= 0x01;
    std::ofstream(file, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    recording_file_writer w;
    EXPECT_FALSE(w.open_append(file).ok());
    auto s = read_recording_file(file, nullptr);
    ASSERT_TRUE(s.ok());
    EXPECT_TRUE(s->corruption);
    EXPECT_GT(s->records, 0u);
  }
}

// A recorder stopped before the session's END closes the file with its stop (a STATS record):
// read back, the file says so; continued with more of the session, it no longer ends stopped,
// and a file cut short before the stop (a crash) has none. Both file versions.
TEST(RecordingFile, ARecordersStopIsReadBackUntilTheSessionGoesOn) {
  for (const std::uint16_t version : {1, 2}) {
    SCOPED_TRACE(version);
    temp_dir dir;
    const auto file = dir.path / "stopped.ksr";
    auto session = small_session();
    session.pop_back();  // no END: the session goes on
    const std::size_t half = session.size() / 2;
    const recorder_stop stop{stop_reason::interrupt, 66, 33};
    {
      recording_file_writer w;
      ASSERT_TRUE(w.create(file, {.version = version}).ok());
      for (std::size_t i = 0; i < half; ++i) ASSERT_TRUE(w.append(session[i]).ok());
      ASSERT_TRUE(w.append(to_stats(stop)).ok());
      ASSERT_TRUE(w.close().ok());
    }
    auto read = read_recording_file(file, nullptr);
    ASSERT_TRUE(read.ok()) << read.err().describe();
    ASSERT_TRUE(read->stopped.has_value());
    EXPECT_EQ(*read->stopped, stop);
    EXPECT_EQ(describe(*read->stopped), "stopped by the recorder at frame 66 (SIGINT)");
    EXPECT_EQ(read->discarded_bytes, 0u);

    // A crash before the stop was written: the same records without it.
    const auto crashed = dir.path / "crashed.ksr";
    {
      recording_file_writer w;
      ASSERT_TRUE(w.create(crashed, {.version = version}).ok());
      for (std::size_t i = 0; i < half; ++i) ASSERT_TRUE(w.append(session[i]).ok());
      ASSERT_TRUE(w.flush().ok());
    }  // not closed: no INDEX either
    auto cut = read_recording_file(crashed, nullptr);
    ASSERT_TRUE(cut.ok());
    EXPECT_FALSE(cut->stopped.has_value());

    // Continued (record --append): the rest of the session follows the stop, which stays in the
    // file; the session records read back are the whole session's.
    {
      recording_file_writer w;
      auto state = w.open_append(file);
      ASSERT_TRUE(state.ok()) << state.err().describe();
      ASSERT_EQ(state->last_seq(), proto::session_seq(session[half - 1]));
      for (std::size_t i = half; i < session.size(); ++i) ASSERT_TRUE(w.append(session[i]).ok());
      ASSERT_TRUE(w.close().ok());
    }
    std::vector<proto::message> got;
    std::size_t stops = 0;
    auto again = read_recording_file(file, [&](const proto::record& r) {
      if (const auto* st = std::get_if<proto::stats>(&r.body)) stops += recorder_stop_of(*st).has_value() ? 1 : 0;
      if (proto::session_seq(r.body)) got.push_back(r.body);
    });
    ASSERT_TRUE(again.ok());
    EXPECT_FALSE(again->stopped.has_value()) << "the session went on after the stop";
    EXPECT_EQ(stops, 1u);
    ASSERT_EQ(got.size(), session.size());
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(same_record(got[i], session[i])) << i;
  }
}

TEST(RecorderStop, OnlyAWholeStatementIsAStop) {
  const recorder_stop s{stop_reason::terminate, 123456789, std::nullopt};
  EXPECT_EQ(recorder_stop_of(to_stats(s)), s);
  EXPECT_EQ(describe(s), "stopped by the recorder at frame 123456789 (SIGTERM)");
  // A reason this reader does not know is still a stop.
  const auto unknown = recorder_stop_of(proto::stats{{{"recorder.stop_reason", 9}, {"recorder.stop_frame", 5}}});
  ASSERT_TRUE(unknown.has_value());
  EXPECT_EQ(describe(*unknown), "stopped by the recorder at frame 5 (reason 9)");
  // The daemon's counters, or values that are not whole numbers, are not.
  EXPECT_FALSE(recorder_stop_of(proto::stats{{{"frames_in", 100}, {"recorder.stop_frame", 5}}}));
  EXPECT_FALSE(recorder_stop_of(proto::stats{{{"recorder.stop_reason", 1.5}}}));
  EXPECT_FALSE(recorder_stop_of(proto::stats{{{"recorder.stop_reason", 0}}}));
  EXPECT_FALSE(recorder_stop_of(proto::stats{{{"recorder.stop_reason", 2}, {"recorder.stop_frame", -1}}}));
}

TEST(Backoff, DoublesUpToTheCeilingAndResets) {
  backoff b(100ms, 350ms);
  EXPECT_EQ(b.next(), 100ms);
  EXPECT_EQ(b.next(), 200ms);
  EXPECT_EQ(b.next(), 350ms);
  EXPECT_EQ(b.next(), 350ms);
  b.reset();
  EXPECT_EQ(b.next(), 100ms);
}

}  // namespace
}  // namespace knotstream::client
