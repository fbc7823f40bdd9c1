// (d) knotstreamd killed with SIGKILL mid-session and restarted on the same port and spool
// directory, with a recorder connected throughout. The dead session's spool reads back whole up
// to its last flush and holds the same records the recorder got; the restart leaves those files
// alone; the recorder is told the session is gone (a new session: another session id, seq from 0)
// and records it to the end. (tests/daemon/process_test.cpp checks one spool's readability after
// a kill; this is the restart, the recorder and the comparison.)
#include <gtest/gtest.h>

#include "fault_support.hpp"
#include "knotstream/drivers/replay_file.hpp"

namespace knotstream::faults {
namespace {

std::vector<std::string> daemon_args(std::uint16_t port, const std::string& spool) {
  // The bundled recording (18 markers) at its own 240 Hz, looped.
  return {"--replay",         test::bundled_recording().string(),
          "--paced",          "true",
          "--loop",           "true",
          "--port",           std::to_string(port),
          "--spool",          spool,
          "--flush-interval", "50ms",
          "--rotate-bytes",   "4KiB",
          "--sync-interval",  "100ms",
          "--error-bound",    "1mm",
          "--log-level",      "info"};
}

// The spool files of one daemon run (name prefix "session-<id>"), by file name.
std::map<std::string, std::vector<std::uint8_t>> spool_files(const std::filesystem::path& dir) {
  std::map<std::string, std::vector<std::uint8_t>> out;
  for (const auto& f : std::filesystem::directory_iterator(dir))
    out[f.path().filename().string()] = read_bytes(f.path());
  return out;
}

// Records in the spool so far (every file's whole records; the one being written may end torn).
std::size_t spooled_records(const std::filesystem::path& dir) {
  std::size_t n = 0;
  for (const auto& file : spool_files(dir)) n += protocol::read_recording(file.second).records.size();
  return n;
}

// Session records in the recorder's file from the first DESCRIPTOR of a session other than the
// file's first one on (0 while there is none, or the file is not there yet).
std::size_t records_of_the_next_session(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return 0;
  const auto c = protocol::read_recording(read_bytes(path));
  std::optional<protocol::session_id> first;
  std::size_t n = 0;
  for (const auto& r : c.records) {
    const auto* d = std::get_if<protocol::descriptor>(&r.body);
    if (d && !first) first = d->session;
    if (n > 0 || (d && d->session != *first)) n += protocol::session_seq(r.body).has_value();
  }
  return n;
}

TEST(DaemonKill, SigkillAndRestartOnTheSameSpoolLosesOnlyWhatIsReported) {
  test::watchdog w(100s, "DaemonKill.SigkillAndRestartOnTheSameSpool...");
  temp_dir dir("daemon-kill");
  const auto spool = dir.path / "spool";
  const auto port = test::free_tcp_port();
  const std::string rec_path = dir / "rec.knrec";

  auto first =
      std::make_unique<daemon_process>(KNOTSTREAMD_PATH, daemon_args(port, spool.string()), dir / "daemon1.log");
  ASSERT_TRUE(first->ready()) << read_text(dir / "daemon1.log");
  auto rec = start_recorder(first->endpoint, rec_path);
  // Mid-session and mid-file: the spool rotated twice, holds more than 45 records, and its newest
  // file has been flushed once (a rotation also flushes the file it closes: without this the kill
  // would follow the rotation that made the count, into the new file's first 50 ms).
  ASSERT_TRUE(wait_until(
      [&] {
        const auto files = spool_files(spool);
        return files.size() >= 3 && !files.rbegin()->second.empty() && spooled_records(spool) > 45;
      },
      30s, "the spool to fill three files", 200ms))
      << read_text(dir / "daemon1.log");
  first->process().signal(SIGKILL);
  ASSERT_EQ(first->process().wait_exit(5s), 128 + SIGKILL);
  first.reset();
  const auto dead = spool_files(spool);
  std::printf("injected: SIGKILL of knotstreamd mid-session at 240 Hz; %zu spool files left\n",
              dead.size());
  ASSERT_GE(dead.size(), 2u);

  daemon_process second(KNOTSTREAMD_PATH, daemon_args(port, spool.string()), dir / "daemon2.log");
  ASSERT_TRUE(second.ready()) << read_text(dir / "daemon2.log");
  // The recorder reconnects by itself; once it has recorded the new session a while, end it.
  ASSERT_TRUE(wait_until([&] { return records_of_the_next_session(rec_path) >= 20; }, 30s,
                         "the recorder to record 20 records of the restarted session", 200ms))
      << read_text(dir / "daemon2.log");
  second.process().signal(SIGTERM);
  EXPECT_EQ(second.process().wait_exit(10s), 0);
  EXPECT_EQ(rec->wait_exit(15s), 0);

  // 1. The restart left the dead session's files as they were, and started files of its own.
  const auto now = spool_files(spool);
  for (const auto& [name, bytes] : dead) {
    ASSERT_TRUE(now.count(name)) << name << " vanished";
    EXPECT_TRUE(now.at(name) == bytes) << name << " was changed by the restarted daemon";
  }
  EXPECT_GT(now.size(), dead.size());

  // 2. The dead session's spool: whole records only, every seq from 0 to the last flush once
  // (each file repeats the DESCRIPTOR in force: the same record, the same seq).
  std::map<std::uint64_t, protocol::record> spooled;
  for (const auto& [name, bytes] : dead) {
    auto c = protocol::read_recording(bytes);
    EXPECT_FALSE(c.failure.has_value()) << name << ": " << c.failure->describe();
    EXPECT_EQ(c.discarded_bytes, 0u) << name;
    for (auto& r : c.records) {
      const auto s = protocol::session_seq(r.body);
      if (!s) continue;
      auto [it, fresh] = spooled.emplace(*s, r);
      if (!fresh) {
        EXPECT_TRUE(it->second == r) << name << ": seq " << *s << " differs between files";
      }
    }
  }
  ASSERT_TRUE(contiguous_from_zero(spooled)) << "the spool has holes";

  // 3. The recorder's file: the dead session (no END), then the new one from seq 0 to its END.
  const auto records = recorded_session(rec_path);
  std::vector<protocol::record> old_part, new_part;
  std::optional<protocol::session_id> first_session;
  for (const auto& r : records) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body); d && !first_session)
      first_session = d->session;
    const auto* d = std::get_if<protocol::descriptor>(&r.body);
    if (!new_part.empty() || (d && first_session && d->session != *first_session))
      new_part.push_back(r);
    else
      old_part.push_back(r);
  }
  const auto old_seq = by_seq(old_part);
  ASSERT_TRUE(contiguous_from_zero(old_seq));
  for (const auto& [s, r] : old_seq) EXPECT_FALSE(std::holds_alternative<protocol::end>(r.body));
  ASSERT_FALSE(new_part.empty()) << "the recorder did not record the restarted daemon's session";
  ASSERT_TRUE(std::holds_alternative<protocol::descriptor>(new_part.front().body));
  EXPECT_EQ(*protocol::session_seq(new_part.front().body), 0u);
  // What both hold of the dead session is identical: the spool is what the clients were sent.
  std::size_t common = 0;
  for (const auto& [s, r] : old_seq) {
    if (!spooled.count(s)) continue;
    EXPECT_TRUE(test::same_record_or_bare(spooled.at(s), r)) << "seq " << s << " differs between the recorder and the spool";
    ++common;
  }
  std::printf(
      "dead session: recorder has seq 0..%llu, spool has 0..%llu (%zu in common); "
      "the recorder then got a new session of %zu records\n",
      static_cast<unsigned long long>(old_seq.rbegin()->first),
      static_cast<unsigned long long>(spooled.rbegin()->first), common, new_part.size());
  EXPECT_GT(common, 30u);
  // Both runs are complete and within the bound as far as they go.
  const auto a_old = account_replay(old_part, bundled());
  expect_nothing_lost_silently(a_old, "the killed session as recorded");
  const auto a_new = account_replay(new_part, bundled());
  expect_nothing_lost_silently(a_new, "the restarted session");
  EXPECT_TRUE(a_new.end.has_value()) << "no END for the restarted session";
  EXPECT_TRUE(a_old.dropped.empty() && a_new.dropped.empty()) << "a replay drops no frame";

  // 4. The dead session's spool files replay (`knotstreamd --replay`, knotstream-sim): none has
  // the session's END, so each is reported cut short at its end (whole records: nothing
  // discarded), and what it recovers lies within the bound of the source (looped: session frame
  // f is frame f mod n of the recording). Never taken as whole, never corrupt.
  const trajectory& src = bundled();
  std::size_t replayed = 0, compared = 0;
  for (const auto& [name, bytes] : dead) {
    std::optional<drivers::recording_cut> cut;
    auto t = drivers::decode_knotstream_recording(bytes, &cut);
    if (!t) {
      // A file killed right after it was opened: no frame was final in it yet. (Killed before
      // its first flush, 50 ms at most, it is empty: the header is written with the records.)
      if (bytes.empty()) continue;
      EXPECT_NE(t.err().message.find("cut short at byte " + std::to_string(bytes.size()) +
                                     ": the session has no END record"),
                std::string::npos)
          << name << ": " << t.err().describe();
      continue;
    }
    ++replayed;
    ASSERT_TRUE(cut.has_value()) << name << " replayed as a whole session";
    EXPECT_EQ(cut->at_byte, bytes.size()) << name;
    EXPECT_EQ(cut->discarded_bytes, 0u) << name;
    EXPECT_EQ(cut->frames, t->frames) << name;
    ASSERT_EQ(t->labels, src.labels) << name;
    const auto first = static_cast<std::size_t>(t->first_frame);
    for (std::size_t f = 0; f < t->frames; ++f)
      for (std::size_t m = 0; m < t->marker_count(); ++m) {
        if (!t->is_valid(f, m)) continue;
        const std::size_t s = (first + f) % src.frames;
        ASSERT_TRUE(src.is_valid(s, m)) << name << " frame " << first + f << " marker " << m;
        ASSERT_LE(distance(t->at(f, m), src.at(s, m)), 1.0 + 1e-9) << name << " frame " << first + f;
        ++compared;
      }
  }
  std::printf("dead session's spool: %zu of %zu files replay, cut short at their end; %zu samples within 1 mm\n",
              replayed, dead.size(), compared);
  EXPECT_GE(replayed, dead.size() - 1);
  EXPECT_GT(compared, 1000u);

  // 5. The tools say the recorder's file spans two sessions (issue #18 item 15): `info` lists them
  // and how each ended, with a warning; `decode` refuses without --session and writes each with
  // --session all, the dead session's frames that never became final left out and said.
  const auto info = test::run_to_exit(KNOTSTREAM_TOOL_PATH, dir, {"info", rec_path});
  EXPECT_EQ(info.exit_code, 0) << info.out << info.err;
  EXPECT_NE(info.out.find("sessions                     2"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find(": cut: the daemon's session ended without END"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("the file spans 2 sessions"), std::string::npos) << info.out;
  const std::string csv = dir / "rec.csv";
  const auto refused = test::run_to_exit(KNOTSTREAM_TOOL_PATH, dir, {"decode", rec_path, "-o", csv});
  EXPECT_EQ(refused.exit_code, 2) << refused.out << refused.err;
  EXPECT_NE(refused.err.find("spans 2 sessions"), std::string::npos) << refused.err;
  const auto each = test::run_to_exit(KNOTSTREAM_TOOL_PATH, dir, {"decode", rec_path, "-o", csv, "--session", "all"});
  EXPECT_EQ(each.exit_code, 0) << each.out << each.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "rec-1.csv") && std::filesystem::exists(dir / "rec-2.csv")) << each.out;
  EXPECT_NE(each.out.find("frames of session 1 were never final (cut: the daemon's session ended without END)"),
            std::string::npos)
      << each.out;
  std::printf("tools on the recorder's file:\n%s", each.out.c_str());
}

}  // namespace
}  // namespace knotstream::faults
