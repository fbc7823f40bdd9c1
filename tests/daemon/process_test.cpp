// knotstreamd as a process: systemd notification, signals, kill -9 and the spool, --help.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/daemon_process.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/test_client.hpp"

namespace {

using namespace std::chrono_literals;

using knotstream::test::listen_endpoint;
using knotstream::test::notify_socket;

using knotstream::test::child_process;
using knotstream::test::wait_until;

// The spool directory's file count (0 while it does not exist yet), and whether its newest file
// (session-<id>-NNNN: the greatest name) has been flushed at least once.
struct spool_progress {
  std::size_t files = 0;
  bool newest_flushed = false;
};
spool_progress spool_progress_of(const std::filesystem::path& dir) {
  spool_progress p;
  std::error_code ec;
  std::filesystem::path newest;
  for (auto it = std::filesystem::directory_iterator(dir, ec); !ec && it != std::filesystem::directory_iterator(); ++it) {
    ++p.files;
    if (it->path().filename() > newest.filename()) newest = it->path();
  }
  p.newest_flushed = p.files > 0 && std::filesystem::file_size(newest, ec) > 0 && !ec;
  return p;
}

std::vector<std::string> replay_args() {
  return {"--replay", knotstream::test::bundled_recording().string(), "--paced", "true", "--rate", "1000",
          "--loop", "true", "--port", "0", "--log-level", "warn"};
}

TEST(Process, NotifySocketSeesReadyAfterTheListenerIsBoundThenWatchdogPings) {
  notify_socket ns;
  child_process d(KNOTSTREAMD_PATH, replay_args(), {"NOTIFY_SOCKET=" + ns.path(), "WATCHDOG_USEC=200000"});
  std::optional<std::string> ready;
  int watchdogs = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 5s && (!ready || watchdogs < 3)) {
    auto m = ns.receive();
    if (!m) continue;
    if (m->find("READY=1") != std::string::npos) ready = *m;
    if (m->find("WATCHDOG=1") != std::string::npos) {
      EXPECT_TRUE(ready.has_value()) << "a watchdog ping before READY";
      ++watchdogs;
    }
  }
  ASSERT_TRUE(ready.has_value());
  EXPECT_GE(watchdogs, 3);
  // READY=1 came with the bound address: the listener takes a client at once.
  const auto endpoint = listen_endpoint(*ready);
  ASSERT_FALSE(endpoint.empty()) << *ready;
  knotstream::test::test_client c(static_cast<std::uint16_t>(std::stoi(endpoint.substr(10))));
  EXPECT_NO_THROW(c.handshake());
  c.close();
  // SIGTERM: a clean finish, STOPPING=1, exit 0.
  ::kill(d.pid(), SIGTERM);
  bool stopping = false;
  for (int i = 0; i < 25 && !stopping; ++i) {
    if (auto s = ns.receive()) stopping = s->find("STOPPING=1") != std::string::npos;
  }
  EXPECT_TRUE(stopping);
  EXPECT_EQ(d.wait_exit(5s), 0);
}

// A notification socket nobody reads fills up (net.unix.max_dgram_qlen datagrams, 10 by
// default): with 5 ms watchdog pings that takes 55 ms. A blocking send would then stop the loop
// and with it the capture and every client; the daemon drops the message instead.
TEST(Process, AnUnreadNotifySocketNeverStallsTheLoop) {
  const knotstream::test::watchdog guard(20s, "AnUnreadNotifySocketNeverStallsTheLoop (the loop stalled)");
  notify_socket ns;
  child_process d(KNOTSTREAMD_PATH, replay_args(), {"NOTIFY_SOCKET=" + ns.path(), "WATCHDOG_USEC=10000"});
  std::optional<std::string> ready;
  for (int i = 0; i < 25 && !ready; ++i) {
    if (auto m = ns.receive(); m && m->find("READY=1") != std::string::npos) ready = *m;
  }
  ASSERT_TRUE(ready.has_value());
  const auto endpoint = listen_endpoint(*ready);
  ASSERT_FALSE(endpoint.empty()) << *ready;
  // Unread, the queue fills within about 55 ms; from then on every ping meets a full socket.
  ASSERT_TRUE(wait_until([&] { return ns.queue_full(); }, 10s, "the unread notify socket to fill"));
  knotstream::test::test_client c(static_cast<std::uint16_t>(std::stoi(endpoint.substr(10))));
  c.set_timeout(5s);
  ASSERT_NO_THROW(c.handshake());
  c.send(knotstream::protocol::subscribe{});
  std::size_t knots = 0;
  for (const auto& r : c.read_session(16)) knots += std::holds_alternative<knotstream::protocol::knots>(r.body) ? 1 : 0;
  EXPECT_GE(knots, 5u) << "the loop stalled";
  c.close();
  ::kill(d.pid(), SIGTERM);
  EXPECT_EQ(d.wait_exit(5s), 0);
}

TEST(Process, KillNineLeavesASpoolThatReadsBackUpToItsLastFlush) {
  const knotstream::test::temp_dir scratch("kill9");
  const auto dir = scratch.path / "spool";
  auto args = replay_args();
  args.insert(args.end(), {"--spool", dir.string(), "--flush-interval", "50ms", "--rotate-bytes", "4KiB", "--sync-interval", "100ms"});
  knotstream::test::daemon_process d(KNOTSTREAMD_PATH, args, scratch / "daemon.log");
  ASSERT_TRUE(d.ready()) << knotstream::test::read_text(scratch / "daemon.log");
  // Two files rotated at 4 KiB and a third begun and flushed once: the kill falls mid-session,
  // mid-file (not into a new file's first 50 ms, before its first flush).
  ASSERT_TRUE(wait_until(
      [&] {
        const auto p = spool_progress_of(dir);
        return p.files >= 3 && p.newest_flushed;
      },
      30s, "the spool to rotate twice"));
  d.process().signal(SIGKILL);
  EXPECT_EQ(d.process().wait_exit(5s), 128 + SIGKILL);
  std::vector<std::filesystem::path> paths;
  for (const auto& f : std::filesystem::directory_iterator(dir)) paths.push_back(f.path());
  std::sort(paths.begin(), paths.end());  // session-<id>-NNNN: in the order they were opened
  std::size_t files = 0, records = 0;
  for (const auto& p : paths) {
    auto rec = knotstream::protocol::read_recording(knotstream::test::read_bytes(p));
    EXPECT_FALSE(rec.failure.has_value()) << p << ": " << rec.failure->describe();
    EXPECT_EQ(rec.discarded_bytes, 0u) << p;  // whole records only, at every flush
    ++files;
    // The newest file may have been opened after the last flush: it then reads back empty.
    if (rec.records.empty() && p == paths.back()) continue;
    ASSERT_FALSE(rec.records.empty()) << p;
    EXPECT_TRUE(std::holds_alternative<knotstream::protocol::descriptor>(rec.records.front().body));
    records += rec.records.size();
  }
  EXPECT_GE(files, 2u);  // rotated at 4 KiB
  EXPECT_GT(records, 30u);
}

#ifdef KNOTSTREAM_TOOL_PATH
std::vector<knotstream::protocol::record> session_records_of(const std::filesystem::path& p) {
  auto c = knotstream::protocol::read_recording(knotstream::test::read_bytes(p));
  EXPECT_FALSE(c.failure.has_value()) << p << ": " << c.failure->describe();
  std::vector<knotstream::protocol::record> out;
  for (auto& r : c.records) {
    if (knotstream::protocol::session_seq(r.body)) out.push_back(std::move(r));
  }
  return out;
}

TEST(Process, RecorderKilledAndRestartedWritesTheSameSessionAsAnUninterruptedOne) {
  const knotstream::test::temp_dir dir("rec");
  knotstream::test::daemon_process d(KNOTSTREAMD_PATH,
                                     {"--replay", knotstream::test::bundled_recording().string(), "--paced", "true",
                                      "--rate", "400", "--port", "0", "--log-level", "warn"},
                                     dir / "daemon.log");
  ASSERT_TRUE(d.ready()) << knotstream::test::read_text(dir / "daemon.log");
  const std::string ep = d.endpoint;
  const std::string tool = KNOTSTREAM_TOOL_PATH;
  const auto whole = dir.path / "whole.knrec", cut = dir.path / "cut.knrec";
  child_process a(tool, {"record", ep, "-o", whole.string(), "-q"});
  auto b = std::make_unique<child_process>(tool, std::vector<std::string>{"record", ep, "-o", cut.string(), "-q"});
  // Mid-session (1.65 s at 400 Hz): the recorder's first flush (every 500 ms) put records in
  // its file after the 16-byte header.
  ASSERT_TRUE(wait_until(
      [&] {
        std::error_code ec;
        const auto n = std::filesystem::file_size(cut, ec);
        return !ec && n > knotstream::protocol::k_file_header_size;
      },
      10s, "the recorder to write records"));
  b->signal(SIGKILL);  // the recorder dies
  EXPECT_EQ(b->wait_exit(5s), 128 + SIGKILL);
  b = std::make_unique<child_process>(tool,
                                      std::vector<std::string>{"record", ep, "-o", cut.string(), "--append", "-q"});
  EXPECT_EQ(a.wait_exit(15s), 0);
  EXPECT_EQ(b->wait_exit(15s), 0);
  const auto ra = session_records_of(whole), rb = session_records_of(cut);
  ASSERT_FALSE(ra.empty());
  EXPECT_TRUE(std::holds_alternative<knotstream::protocol::end>(ra.back().body));
  EXPECT_EQ(ra.size(), rb.size());
  EXPECT_TRUE(ra == rb) << "the resumed recording differs";
}
#endif

TEST(Process, HelpExplainsEveryOptionAndBadConfigNamesTheKey) {
  const auto out = std::filesystem::temp_directory_path() / ("knotstreamd-help-" + std::to_string(::getpid()));
  const std::string exe = KNOTSTREAMD_PATH;
  ASSERT_EQ(std::system((exe + " --help > " + out.string() + " 2>&1").c_str()), 0);
  const std::string help = knotstream::test::read_text(out);
  for (const char* opt : {"--config", "--replay", "--device", "--usb-id", "--error-bound", "--max-latency", "--listen", "--port",
                          "--metrics-port", "--retention", "--spool", "--max-clients", "--token-file", "--log-level"}) {
    EXPECT_NE(help.find(opt), std::string::npos) << opt;
  }
  const int rc = std::system((exe + " --replay x.c3d --error-bound 5parsecs > " + out.string() + " 2>&1").c_str());
  EXPECT_NE(rc, 0);
  const std::string err = knotstream::test::read_text(out);
  EXPECT_NE(err.find("codec.error_bound"), std::string::npos) << err;
  std::filesystem::remove(out);
}

}  // namespace
