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
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/test_client.hpp"

namespace {

using namespace std::chrono_literals;

using knotstream::test::listen_endpoint;
using knotstream::test::notify_socket;

// knotstreamd (or, with exe_override, another program) in a child process.
struct daemon_process : knotstream::test::child_process {
  static inline std::string exe_override;  // run another program (the knotstream tool)
  daemon_process(std::vector<std::string> args, std::vector<std::string> env)
      : child_process(exe_override.empty() ? std::string(KNOTSTREAMD_PATH) : exe_override, std::move(args),
                      std::move(env)) {}
};

std::vector<std::string> replay_args() {
  return {"--replay", knotstream::test::bundled_recording().string(), "--paced", "true", "--rate", "1000",
          "--loop", "true", "--port", "0", "--log-level", "warn"};
}

TEST(Process, NotifySocketSeesReadyAfterTheListenerIsBoundThenWatchdogPings) {
  notify_socket ns;
  daemon_process d(replay_args(), {"NOTIFY_SOCKET=" + ns.path(), "WATCHDOG_USEC=200000"});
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
  daemon_process d(replay_args(), {"NOTIFY_SOCKET=" + ns.path(), "WATCHDOG_USEC=10000"});
  std::optional<std::string> ready;
  for (int i = 0; i < 25 && !ready; ++i) {
    if (auto m = ns.receive(); m && m->find("READY=1") != std::string::npos) ready = *m;
  }
  ASSERT_TRUE(ready.has_value());
  const auto endpoint = listen_endpoint(*ready);
  ASSERT_FALSE(endpoint.empty()) << *ready;
  std::this_thread::sleep_for(500ms);  // about 100 pings unread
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
  const auto dir = std::filesystem::temp_directory_path() / ("knotstreamd-kill9-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  notify_socket ns;
  auto args = replay_args();
  args.insert(args.end(), {"--spool", dir.string(), "--flush-interval", "50ms", "--rotate-bytes", "4KiB", "--sync-interval", "100ms"});
  daemon_process d(args, {"NOTIFY_SOCKET=" + ns.path()});
  for (int i = 0; i < 25; ++i) {
    auto m = ns.receive();
    if (m && m->find("READY=1") != std::string::npos) break;
  }
  std::this_thread::sleep_for(1500ms);
  ::kill(d.pid(), SIGKILL);
  EXPECT_EQ(d.wait_exit(5s), 128 + SIGKILL);
  std::vector<std::filesystem::path> paths;
  for (const auto& f : std::filesystem::directory_iterator(dir)) paths.push_back(f.path());
  std::sort(paths.begin(), paths.end());  // session-<id>-NNNN: in the order they were opened
  std::size_t files = 0, records = 0;
  for (const auto& p : paths) {
    std::ifstream in(p, std::ios::binary);
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto rec = knotstream::protocol::read_recording(bytes);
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
  std::filesystem::remove_all(dir);
}

#ifdef KNOTSTREAM_TOOL_PATH
std::vector<knotstream::protocol::record> session_records_of(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto c = knotstream::protocol::read_recording(bytes);
  EXPECT_FALSE(c.failure.has_value()) << p << ": " << c.failure->describe();
  std::vector<knotstream::protocol::record> out;
  for (auto& r : c.records) {
    if (knotstream::protocol::session_seq(r.body)) out.push_back(std::move(r));
  }
  return out;
}

TEST(Process, RecorderKilledAndRestartedWritesTheSameSessionAsAnUninterruptedOne) {
  const auto dir = std::filesystem::temp_directory_path() / ("knotstream-rec-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  notify_socket ns;
  daemon_process d({"--replay", knotstream::test::bundled_recording().string(), "--paced", "true", "--rate", "400",
                    "--port", "0", "--log-level", "warn"},
                   {"NOTIFY_SOCKET=" + ns.path()});
  std::string ready;
  for (int i = 0; i < 25 && ready.empty(); ++i) {
    auto m = ns.receive();
    if (m && m->find("READY=1") != std::string::npos) ready = *m;
  }
  const std::string ep = listen_endpoint(ready);
  ASSERT_FALSE(ep.empty()) << ready;
  const std::string tool = KNOTSTREAM_TOOL_PATH;
  const auto whole = dir / "whole.knrec", cut = dir / "cut.knrec";
  daemon_process::exe_override = tool;
  daemon_process a({"record", ep, "-o", whole.string(), "-q"}, {});
  daemon_process b({"record", ep, "-o", cut.string(), "-q"}, {});
  std::this_thread::sleep_for(800ms);  // mid-session (1.65 s at 400 Hz)
  ::kill(b.pid(), SIGKILL);              // the recorder dies
  EXPECT_EQ(b.wait_exit(5s), 128 + SIGKILL);
  daemon_process b2({"record", ep, "-o", cut.string(), "--append", "-q"}, {});
  daemon_process::exe_override.clear();
  EXPECT_EQ(a.wait_exit(15s), 0);
  EXPECT_EQ(b2.wait_exit(15s), 0);
  const auto ra = session_records_of(whole), rb = session_records_of(cut);
  ASSERT_FALSE(ra.empty());
  EXPECT_TRUE(std::holds_alternative<knotstream::protocol::end>(ra.back().body));
  EXPECT_EQ(ra.size(), rb.size());
  EXPECT_TRUE(ra == rb) << "the resumed recording differs";
  std::filesystem::remove_all(dir);
}
#endif

TEST(Process, HelpExplainsEveryOptionAndBadConfigNamesTheKey) {
  const auto out = std::filesystem::temp_directory_path() / ("knotstreamd-help-" + std::to_string(::getpid()));
  const std::string exe = KNOTSTREAMD_PATH;
  ASSERT_EQ(std::system((exe + " --help > " + out.string() + " 2>&1").c_str()), 0);
  std::ifstream in(out);
  std::string help((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* opt : {"--config", "--replay", "--device", "--usb-id", "--error-bound", "--max-latency", "--listen", "--port",
                          "--metrics-port", "--retention", "--spool", "--max-clients", "--token-file", "--log-level"}) {
    EXPECT_NE(help.find(opt), std::string::npos) << opt;
  }
  const int rc = std::system((exe + " --replay x.c3d --error-bound 5parsecs > " + out.string() + " 2>&1").c_str());
  EXPECT_NE(rc, 0);
  std::ifstream in2(out);
  std::string err((std::istreambuf_iterator<char>(in2)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("codec.error_bound"), std::string::npos) << err;
  std::filesystem::remove(out);
}

}  // namespace
