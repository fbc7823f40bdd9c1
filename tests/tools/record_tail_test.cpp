// `knotstream record` and `knotstream tail` as processes against knotstreamd on loopback (a looped
// corpus replay), and against addresses where no knotstream server is: how a recording stops
// (--duration, SIGINT, SIGTERM) and what the file then says, the summary against what the file
// holds, an existing file, and wrong endpoints that must end in a clear error.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sys/resource.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "knotstream/test/corpus.hpp"
#include "knotstream/test/daemon_process.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/wait.hpp"
#include "tool_runner.hpp"

// Exit statuses are core/include/knotstream/core/exit_code.hpp's: 2 usage, 6 peer_failure.
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace std::chrono_literals;
using knotstream::test::read_text;
using knotstream::test::temp_dir;
using knotstream::test::wait_until;
using knotstream::test::tools::parse_json;
using knotstream::test::tools::run_tool;
using knotstream::test::tools::run_result;

const std::string k_tool = KNOTSTREAM_TOOL_PATH;
const std::string k_daemon = KNOTSTREAMD_PATH;

// knotstreamd replaying Qualisys.c3d (340 frames at 200 Hz, 55 markers) in a loop, in real time,
// with a SYNC every 200 ms; `extra` adds options. Its log is dir/<name>.log.
knotstream::test::daemon_process looped_daemon(const temp_dir& dir, const std::string& name,
                                               std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"--replay",        (knotstream::test::corpus_dir() / "Qualisys.c3d").string(),
                                "--paced",         "true",
                                "--loop",          "true",
                                "--sync-interval", "200ms",
                                "--port",          "0",
                                "--log-level",     "warn"};
  args.insert(args.end(), extra.begin(), extra.end());
  return knotstream::test::daemon_process(k_daemon, std::move(args), dir / (name + ".log"));
}

json info_json(const temp_dir& dir, const std::string& file, int expect_exit = 0) {
  const auto r = run_tool(k_tool, dir, {"info", file, "--json"});
  EXPECT_EQ(r.exit_code, expect_exit) << r.out << r.err;
  return parse_json(r);
}

// What `info` says the recorder's stop is: "stopped by the recorder at frame F (why)", with F the
// first frame the file does not hold.
std::string expected_stop(const json& info, const std::string& why) {
  const auto frame = info["first_frame"].get<std::uint64_t>() + info["details"]["frames_complete"].get<std::uint64_t>();
  return "stopped by the recorder at frame " + std::to_string(frame) + " (" + why + ")";
}

// `record` in a child process until it streams and has written records, then `sig`.
int record_until_signal(const temp_dir& dir, const std::string& endpoint, const std::string& file, int sig,
                        const std::string& tag) {
  const std::string out = dir / (tag + ".out"), err = dir / (tag + ".err");
  knotstream::test::child_process p(k_tool, {"record", endpoint, "-o", file}, {}, {out, err});
  // The recorder says when it streams; the file holds records once it has flushed (twice a second).
  EXPECT_TRUE(wait_until(
      [&] {
        std::error_code ec;
        return read_text(err).find("streaming: subscribed") != std::string::npos && fs::file_size(file, ec) > 400 &&
               !ec;
      },
      30s, "the recorder to stream and write records"))
      << read_text(err);
  p.signal(sig);
  const int code = p.wait_exit(30s);
  EXPECT_EQ(code, 0) << read_text(out) << read_text(err);
  return code;
}

TEST(Record, AStopByDurationSigintOrSigtermLeavesAWholeFileThatSaysWhereAndWhy) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(240s, "Record.AStopByDuration...");
  temp_dir dir("record-stop");
  auto d = looped_daemon(dir, "knotstreamd");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");

  {  // --duration: the recorder's own bound.
    const std::string rec = dir / "duration.ksr";
    const auto r = run_tool(k_tool, dir, {"record", d.endpoint, "-o", rec, "--duration", "1", "-q"}, 60s);
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto info = info_json(dir, rec);
    EXPECT_EQ(info["complete"], true);
    EXPECT_EQ(info["details"]["ending"], "stopped");
    EXPECT_EQ(info["details"]["stopped"], expected_stop(info, "its --duration ran out")) << info["details"];
    EXPECT_GT(info["details"]["frames_complete"].get<std::uint64_t>(), 0u);
    EXPECT_NE(r.out.find(info["details"]["stopped"].get<std::string>()), std::string::npos) << r.out;
  }
  const std::string rec = dir / "signal.ksr";
  {  // Ctrl-C.
    record_until_signal(dir, d.endpoint, rec, SIGINT, "sigint");
    const auto info = info_json(dir, rec);
    EXPECT_EQ(info["details"]["ending"], "stopped");
    EXPECT_EQ(info["details"]["stopped"], expected_stop(info, "SIGINT")) << info["details"];
  }
  std::uint64_t frames_before = 0, skipped_before = 0;
  {  // SIGTERM (systemctl stop), into a file of its own.
    const std::string term = dir / "sigterm.ksr";
    record_until_signal(dir, d.endpoint, term, SIGTERM, "sigterm");
    const auto info = info_json(dir, term);
    EXPECT_EQ(info["details"]["ending"], "stopped");
    EXPECT_EQ(info["details"]["stopped"], expected_stop(info, "SIGTERM")) << info["details"];
    frames_before = info["details"]["frames_complete"].get<std::uint64_t>();
    skipped_before = info["details"]["skipped_records"].get<std::uint64_t>();
  }
  {  // --append continues the stopped session: more frames, nothing skipped at the seam (the
     // daemon retains 60 s), and the file ends with the new stop.
    const std::string term = dir / "sigterm.ksr";
    const auto r = run_tool(k_tool, dir, {"record", d.endpoint, "-o", term, "--append", "--duration", "1", "-q"}, 60s);
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto info = info_json(dir, term);
    EXPECT_EQ(info["details"]["ending"], "stopped");
    EXPECT_EQ(info["details"]["stopped"], expected_stop(info, "its --duration ran out")) << info["details"];
    EXPECT_GT(info["details"]["frames_complete"].get<std::uint64_t>(), frames_before);
    EXPECT_EQ(info["details"]["skipped_records"].get<std::uint64_t>(), skipped_before);
    EXPECT_EQ(info["details"]["records_by_type"]["STATS"], 2) << "both stops stay in the file";
    EXPECT_EQ(info["warnings"], json::array()) << info["warnings"];
  }
}

// A recorder that joins after the daemon has let the start of the session go (1 s retained) gets a
// late-join SKIP; its summary counts it as the file holds it, as info does.
TEST(Record, TheSummaryCountsTheRecordsTheFileLacksAsInfoDoes) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Record.TheSummaryCounts...");
  temp_dir dir("record-late");
  auto d = looped_daemon(dir, "knotstreamd", {"--retention", "1s"});
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");
  // More than the retained second has gone by once the daemon has taken 2 s of frames.
  ASSERT_TRUE(wait_until(
      [&] {
        const auto s = run_tool(k_tool, dir, {"stats", d.endpoint, "--json"}, 30s);
        return s.exit_code == 0 && parse_json(s).value("frames_in", 0.0) > 400.0;
      },
      30s, "the daemon to take 400 frames", 200ms));

  const std::string rec = dir / "late.ksr";
  const auto r = run_tool(k_tool, dir, {"record", d.endpoint, "-o", rec, "--duration", "1", "-q"}, 60s);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto info = info_json(dir, rec);
  const auto skipped = info["details"]["skipped_records"].get<std::uint64_t>();
  ASSERT_GT(skipped, 0u) << "the recorder joined late: " << info["skip_list"];
  EXPECT_EQ(info["skip_list"][0]["reason"], "late join");
  const std::string n = std::to_string(skipped);
  EXPECT_NE(r.out.find(", " + n + " records skipped (" + n + " before the recorder joined)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(" " + std::to_string(info["details"]["records"].get<std::uint64_t>()) + " records, "),
            std::string::npos)
      << r.out;
}

TEST(Record, AnExistingFileIsReplacedOnlyWithForce) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Record.AnExistingFile...");
  temp_dir dir("record-exists");
  const std::string rec = dir / "precious.ksr";
  {
    std::ofstream(rec) << "an earlier recording";
  }
  auto d = looped_daemon(dir, "knotstreamd");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");

  const auto refused = run_tool(k_tool, dir, {"record", d.endpoint, "-o", rec, "--duration", "1", "-q"}, 60s);
  EXPECT_EQ(refused.exit_code, 2)  // exit_code::usage: --force is missing
      << refused.out << refused.err;
  EXPECT_NE(refused.err.find(rec + " exists"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--force"), std::string::npos) << refused.err;
  EXPECT_TRUE(read_text(rec) == "an earlier recording") << "the file was changed";

  // --force with no server there: nothing was recorded, so the old file stays.
  const auto absent = "127.0.0.1:" + std::to_string(knotstream::test::free_tcp_port());
  const auto nothing = run_tool(k_tool, dir, {"record", absent, "-o", rec, "--force", "-q"}, 60s);
  EXPECT_EQ(nothing.exit_code, 6) << nothing.out << nothing.err;
  EXPECT_TRUE(read_text(rec) == "an earlier recording") << "the file was changed";

  const auto forced = run_tool(k_tool, dir, {"record", d.endpoint, "-o", rec, "--force", "--duration", "1", "-q"}, 60s);
  ASSERT_EQ(forced.exit_code, 0) << forced.out << forced.err;
  EXPECT_EQ(info_json(dir, rec)["details"]["ending"], "stopped");
}

// Each within a bound well under the 60 s run_tool allows (-1 there: it hung).
TEST(Record, NoKnotstreamServerAtTheAddressIsAClearErrorAndNoFile) {
  knotstream::test::watchdog w(120s, "Record.NoKnotstreamServer...");
  temp_dir dir("record-absent");
  const auto absent = "127.0.0.1:" + std::to_string(knotstream::test::free_tcp_port());
  for (const std::vector<std::string>& bound : {std::vector<std::string>{}, std::vector<std::string>{"--duration", "1"}}) {
    std::vector<std::string> args{"record", absent, "-o", dir / "none.ksr", "-q"};
    args.insert(args.end(), bound.begin(), bound.end());
    const auto r = run_tool(k_tool, dir, args, 60s);
    EXPECT_EQ(r.exit_code, 6) << r.out << r.err;
    EXPECT_NE(r.err.find(absent), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("connect failed"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("nothing recorded"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "none.ksr")) << "a wrong address leaves no file";
  }
}

TEST(Record, AnotherServicesPortIsNotTakenForAKnotstreamServer) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Record.AnotherServicesPort...");
  temp_dir dir("record-metrics");
  const auto metrics_port = knotstream::test::free_tcp_port();
  auto d = looped_daemon(dir, "knotstreamd", {"--metrics-port", std::to_string(metrics_port)});
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");
  const auto http = "127.0.0.1:" + std::to_string(metrics_port);
  // The Prometheus endpoint accepts the connection and waits for a request: no CHALLENGE comes.
  const auto r = run_tool(k_tool, dir, {"record", http, "-o", dir / "none.ksr", "--handshake-timeout", "1", "-q"}, 60s);
  EXPECT_EQ(r.exit_code, 6) << r.out << r.err;
  EXPECT_NE(r.err.find("no knotstream server at " + http), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "none.ksr"));
  const auto t = run_tool(k_tool, dir, {"tail", http, "--plain", "--handshake-timeout", "1"}, 60s);
  EXPECT_EQ(t.exit_code, 6) << t.out << t.err;
  EXPECT_NE(t.err.find("no knotstream server at " + http), std::string::npos) << t.err;
}

TEST(Tail, AChannelTheServerDoesNotHaveIsAnErrorWithTheServersMessage) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Tail.AChannelTheServerDoesNotHave...");
  temp_dir dir("tail-nope");
  auto d = looped_daemon(dir, "knotstreamd");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");
  const auto t = run_tool(k_tool, dir, {"tail", d.endpoint, "--channels", "NOPE", "--plain", "--updates", "20"}, 60s);
  EXPECT_EQ(t.exit_code, 6) << t.out << t.err;
  EXPECT_NE(t.err.find("no channel matches"), std::string::npos) << t.err;
}

// The updates a `tail --plain` printed, each from its header line on.
std::vector<std::string> updates_of(const std::string& out, const std::string& endpoint) {
  std::vector<std::string> u;
  const std::string head = endpoint + "  frame ";
  for (auto p = out.find(head); p != std::string::npos;) {
    const auto next = out.find(head, p + 1);
    u.push_back(out.substr(p, next == std::string::npos ? std::string::npos : next - p));
    p = next;
  }
  return u;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t p = 0;
  while (p < text.size()) {
    const auto e = text.find('\n', p);
    out.push_back(text.substr(p, e == std::string::npos ? std::string::npos : e - p));
    if (e == std::string::npos) break;
    p = e + 1;
  }
  return out;
}

// Walking_Hybrid_2.c3d (541 frames at 240 Hz, 73 markers) has a hidden marker in almost every
// frame: tail says so (since when), shows positions only of markers in its newest frame, only
// the channels asked for, and no more lines than it is given.
TEST(Tail, ShowsTheChannelsAskedForMarksHiddenMarkersAndFitsItsRows) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Tail.ShowsTheChannelsAskedFor...");
  temp_dir dir("tail-view");
  const auto source = knotstream::test::corpus_dir() / "Walking_Hybrid_2.c3d";
  std::vector<std::string> labels;
  const auto source_info = info_json(dir, source.string());
  for (const auto& m : source_info["markers"]) labels.push_back(m["label"].get<std::string>());
  ASSERT_EQ(labels.size(), 73u);
  auto d = knotstream::test::daemon_process(
      k_daemon,
      {"--replay", source.string(), "--paced", "true", "--loop", "true", "--sync-interval", "200ms", "--port", "0",
       "--log-level", "warn"},
      dir / "knotstreamd.log");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");

  {  // Every marker: positions only at the newest frame, the others hidden since a frame before it.
    const auto t = run_tool(k_tool, dir, {"tail", d.endpoint, "--plain", "--updates", "8"}, 60s);
    ASSERT_EQ(t.exit_code, 0) << t.out << t.err;
    const auto updates = updates_of(t.out, d.endpoint);
    ASSERT_EQ(updates.size(), 8u) << t.out;
    std::size_t hidden = 0, shown = 0;
    for (const auto& u : updates) {
      const auto frame = u.substr(d.endpoint.size() + 8, u.find(' ', d.endpoint.size() + 8) - (d.endpoint.size() + 8));
      if (frame == "-") continue;  // nothing decoded yet
      for (const auto& line : lines_of(u)) {
        if (line.find(" mm  (frame ") != std::string::npos) {
          ++shown;
          EXPECT_NE(line.find("(frame " + frame + ")"), std::string::npos) << "a stale position: " << line;
        } else if (const auto at = line.find("hidden since frame "); at != std::string::npos) {
          ++hidden;
          EXPECT_LE(std::stoull(line.substr(at + 19)), std::stoull(frame)) << line;
        }
      }
    }
    EXPECT_GT(shown, 0u) << t.out;
    EXPECT_GT(hidden, 0u) << t.out;
  }
  {  // --channels: only those (the daemon sends every channel; selection is a hint).
    const auto t = run_tool(k_tool, dir, {"tail", d.endpoint, "--plain", "--updates", "4", "--channels", "L*"}, 60s);
    ASSERT_EQ(t.exit_code, 0) << t.out << t.err;
    const auto updates = updates_of(t.out, d.endpoint);
    ASSERT_FALSE(updates.empty()) << t.out;
    const auto last = lines_of(updates.back());
    std::vector<std::string> want, got;
    for (const auto& l : labels) {
      if (l.starts_with("L")) want.push_back(l);
    }
    for (std::size_t i = 2; i < last.size(); ++i) {
      if (last[i].size() > 2) got.push_back(last[i].substr(2, last[i].find(' ', 2) - 2));
    }
    EXPECT_EQ(got, want) << updates.back();
  }
  {  // --rows: each update fits, and says how many markers it left out.
    const auto t = run_tool(k_tool, dir, {"tail", d.endpoint, "--plain", "--updates", "3", "--rows", "12"}, 60s);
    ASSERT_EQ(t.exit_code, 0) << t.out << t.err;
    const auto updates = updates_of(t.out, d.endpoint);
    ASSERT_EQ(updates.size(), 3u) << t.out;
    for (const auto& u : updates) {
      EXPECT_EQ(lines_of(u).size(), 12u) << u;
      EXPECT_NE(u.find("... 64 more of 73 markers"), std::string::npos) << u;
    }
  }
}


// issue #18 item 14: the recorder's disk refuses writes. A file size limit stands in for a full
// disk (ulimit -f: write(2) fails with EFBIG as it fails with ENOSPC on a full one; no root, no
// mount), raised from outside (prlimit(2)) when the disk "frees".

// `record` under a soft file size limit of `blocks` x 512 bytes (sh's ulimit -f), in a child.
std::unique_ptr<knotstream::test::child_process> record_with_file_limit(const temp_dir& dir, const std::string& tag,
                                                                        int blocks, std::vector<std::string> args) {
  std::vector<std::string> sh{"-c", "ulimit -S -f " + std::to_string(blocks) + " && exec \"$0\" \"$@\"", k_tool};
  sh.insert(sh.end(), args.begin(), args.end());
  return std::make_unique<knotstream::test::child_process>(
      "/bin/sh", std::move(sh), std::vector<std::string>{},
      knotstream::test::child_process::output{dir / (tag + ".out"), dir / (tag + ".err")});
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

TEST(Record, ADiskThatRefusesWritesIsReportedAtOnceAndWhatArrivesMeanwhileIsWrittenWhenItFrees) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Record.ADiskThatRefusesWrites...");
  temp_dir dir("record-disk-frees");
  auto d = looped_daemon(dir, "knotstreamd");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");
  const std::string rec = dir / "rec.ksr", err = dir / "rec.err";
  auto p = record_with_file_limit(dir, "rec", 32, {"record", d.endpoint, "-o", rec});  // 16 KiB
  // Said at once (not at the end), with where the file is whole up to.
  ASSERT_TRUE(wait_until([&] { return read_text(err).find("holding what arrives in memory") != std::string::npos; },
                         30s, "the recorder to report the refused write"))
      << read_text(err);
  EXPECT_NE(read_text(err).find("File too large; the file is whole up to byte"), std::string::npos) << read_text(err);
  // Three ticks of the status line with the disk refusing: records arrive and are held.
  ASSERT_TRUE(wait_until([&] { return count_of(read_text(err), "DISK REFUSES WRITES") >= 3; }, 30s,
                         "three status lines while the disk refuses"))
      << read_text(err);
  {  // Meanwhile the file is a whole recording, cut after a complete record: no torn tail.
    const auto info = info_json(dir, rec, 4);
    EXPECT_EQ(info["details"]["ending"], "no_end");
    EXPECT_EQ(info["details"]["discarded_bytes"], 0);
    EXPECT_LE(info["details"]["file_bytes"].get<std::uint64_t>(), 32u * 512u);
  }
  rlimit unlimited{RLIM_INFINITY, RLIM_INFINITY};
  ASSERT_EQ(::prlimit(p->pid(), RLIMIT_FSIZE, &unlimited, nullptr), 0) << std::strerror(errno);
  ASSERT_TRUE(wait_until([&] { return read_text(err).find("written again after") != std::string::npos; }, 30s,
                         "the recorder to write again"))
      << read_text(err);
  p->signal(SIGINT);
  ASSERT_EQ(p->wait_exit(30s), 0) << read_text(dir / "rec.out") << read_text(err);
  // Whole, stopped by the recorder, and nothing missing: every record from the first on.
  const auto info = info_json(dir, rec);
  EXPECT_EQ(info["complete"], true);
  EXPECT_EQ(info["details"]["ending"], "stopped");
  EXPECT_EQ(info["details"]["skipped_records"], 0);
  EXPECT_EQ(info["details"]["first_seq"], 0);
  EXPECT_GT(info["details"]["file_bytes"].get<std::uint64_t>(), 32u * 512u);
  EXPECT_EQ(info["warnings"], json::array()) << info["warnings"];
  std::printf("the recorder held what arrived while its disk refused writes and wrote it later: %s bytes, %s "
              "records, whole\n",
              info["details"]["file_bytes"].dump().c_str(), info["details"]["records"].dump().c_str());
}

TEST(Record, ADiskThatStaysFullStopsTheRecorderWithAWholeFileAndNoSummaryOfSuccess) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Record.ADiskThatStaysFull...");
  temp_dir dir("record-disk-full");
  auto d = looped_daemon(dir, "knotstreamd");
  ASSERT_TRUE(d.ready()) << read_text(dir / "knotstreamd.log");
  const std::string rec = dir / "rec.ksr";
  auto p = record_with_file_limit(dir, "rec", 32, {"record", d.endpoint, "-o", rec, "-q", "--disk-wait", "1s"});
  ASSERT_EQ(p->wait_exit(60s), 1) << read_text(dir / "rec.out") << read_text(dir / "rec.err");  // exit_code::failure
  const auto out = read_text(dir / "rec.out"), err = read_text(dir / "rec.err");
  EXPECT_EQ(out.find("records,"), std::string::npos) << "a summary of success on stdout:\n" << out;
  EXPECT_EQ(out.find("session ended"), std::string::npos) << out;
  const auto warned = err.find("holding what arrives in memory"), failed = err.find("knotstream: error: ");
  ASSERT_NE(warned, std::string::npos) << err;
  ASSERT_NE(failed, std::string::npos) << err;
  EXPECT_LT(warned, failed) << err;
  EXPECT_NE(err.find("--disk-wait 1s ran out"), std::string::npos) << err;
  // The file is what the error says: whole up to that byte, a recording cut after a complete record.
  const auto info = info_json(dir, rec, 4);
  const auto size = info["details"]["file_bytes"].get<std::uint64_t>();
  EXPECT_NE(err.find("is whole up to byte " + std::to_string(size)), std::string::npos) << err;
  EXPECT_EQ(info["details"]["ending"], "no_end");
  EXPECT_EQ(info["details"]["discarded_bytes"], 0);
  EXPECT_GT(info["details"]["frames_complete"].get<std::uint64_t>(), 0u);
}

}  // namespace
