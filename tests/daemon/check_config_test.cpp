// `knotstreamd --check-config` checks every file the configuration names as the daemon will use
// it (the replay recording, the token file, the spool directory, the log file), with the exit
// status of core/exit_code.hpp, and the daemon refuses to start on the same configuration with
// the same message. A configuration it passes, the daemon starts with.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/process.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using knotstream::exit_code;
using knotstream::to_int;
using knotstream::test::child_process;
using knotstream::test::read_text;
using knotstream::test::temp_dir;

using knotstream::test::run_result;

run_result knotstreamd(const temp_dir& dir, std::vector<std::string> args) {
  return knotstream::test::run_to_exit(KNOTSTREAMD_PATH, dir, std::move(args));
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// A runnable replay configuration in `dir`: token, spool and log all usable.
std::vector<std::string> good_args(const temp_dir& dir) {
  write(dir.path / "token", "s3cret\n");
  return {"--replay", knotstream::test::bundled_recording().string(), "--port", "0", "--token-file", dir / "token",
          "--spool", dir / "spool/new", "--log-file", dir / "logs/knotstreamd.log"};
}

std::vector<std::string> with(std::vector<std::string> args, const std::string& flag, const std::string& value) {
  for (std::size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == flag) {
      args[i + 1] = value;
      return args;
    }
  }
  args.push_back(flag);
  args.push_back(value);
  return args;
}

std::vector<std::string> checking(std::vector<std::string> args) {
  args.insert(args.begin(), "--check-config");
  return args;
}

TEST(CheckConfig, AConfigurationWhoseFilesAreUsablePassesAndCreatesNothing) {
  temp_dir dir("check-config-ok");
  const auto r = knotstreamd(dir, checking(good_args(dir)));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("configuration ok"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.path / "spool")) << "a check creates no directory";
  EXPECT_FALSE(fs::exists(dir.path / "logs"));
}

TEST(CheckConfig, EachUnusableFileIsRefusedNamingItsKeyAndTheDaemonRefusesTheSame) {
  temp_dir dir("check-config-bad");
  const auto good = good_args(dir);
  write(dir.path / "empty", "\n");
  write(dir.path / "plain", "a file, not a directory\n");
  fs::create_directories(dir.path / "a_directory");
  struct bad_case {
    std::string flag, value;
    exit_code status;
    std::string message;
  };
  const std::vector<bad_case> cases = {
      {"--token-file", dir / "missing", exit_code::no_input, "auth.token_file: " + (dir / "missing") + ": no such file"},
      {"--token-file", dir / "a_directory", exit_code::no_input, "auth.token_file: " + (dir / "a_directory") + ": not a regular file"},
      {"--token-file", dir / "empty", exit_code::usage, "auth.token_file: " + (dir / "empty") + " is empty"},
      {"--replay", dir / "missing.c3d", exit_code::no_input, "source.path: " + (dir / "missing.c3d") + ": no such file"},
      {"--spool", dir / "plain/spool", exit_code::usage, "spool.directory: the spool: " + (dir / "plain") + " is not a directory"},
      {"--log-file", dir / "plain/x.log", exit_code::usage, "log.file: the log's directory: " + (dir / "plain") + " is not a directory"},
      {"--log-file", dir / "a_directory", exit_code::usage, "log.file: " + (dir / "a_directory") + " is a directory"},
  };
  for (const auto& c : cases) {
    const auto args = with(good, c.flag, c.value);
    const auto check = knotstreamd(dir, checking(args));
    EXPECT_EQ(check.exit_code, to_int(c.status)) << c.flag << " " << c.value << ": " << check.err;
    EXPECT_NE(check.err.find("knotstreamd: error: " + c.message), std::string::npos) << check.err;
    EXPECT_EQ(check.out.find("configuration ok"), std::string::npos) << check.out;
    // Starting the daemon on it: the same refusal, before anything is opened or bound.
    const auto start = knotstreamd(dir, args);
    EXPECT_EQ(start.exit_code, to_int(c.status)) << c.flag << " " << c.value << ": " << start.err;
    EXPECT_NE(start.err.find(c.message), std::string::npos) << start.err;
  }
  EXPECT_FALSE(fs::exists(dir.path / "spool")) << "a refused start creates no spool";
}

// Permissions, as an unprivileged user: root reads and writes every file, so as root the daemon
// is run as nobody (setpriv, util-linux), from a copy in the test's directory (the build tree may
// be closed to nobody), on a copy of the recording.
TEST(CheckConfig, AFileThisUserCannotReadOrWriteIsRefused) {
  temp_dir dir("check-config-perm");
  ::chmod(dir.path.c_str(), 0755);
  fs::copy_file(KNOTSTREAMD_PATH, dir.path / "knotstreamd");
  fs::copy_file(knotstream::test::bundled_recording(), dir.path / "recording.c3d");
  const auto good = with(good_args(dir), "--replay", dir / "recording.c3d");
  write(dir.path / "locked_token", "s3cret\n");
  ::chmod((dir / "locked_token").c_str(), 0);
  fs::create_directories(dir.path / "locked_dir");
  ::chmod((dir / "locked_dir").c_str(), 0555);
  const auto unprivileged = [&](std::vector<std::string> args) {
    if (::geteuid() != 0) return knotstreamd(dir, std::move(args));  // (the build's own binary)
    const std::string setpriv = "/usr/bin/setpriv";
    if (!fs::exists(setpriv)) return run_result{};  // the expectations below fail, saying so
    args.insert(args.begin(), {"--reuid=nobody", "--regid=nogroup", "--clear-groups", "--", dir / "knotstreamd"});
    return knotstream::test::run_to_exit(setpriv, dir, std::move(args));
  };
  auto r = unprivileged(checking(with(good, "--token-file", dir / "locked_token")));
  EXPECT_EQ(r.exit_code, to_int(exit_code::no_input)) << r.err;
  EXPECT_NE(r.err.find("auth.token_file: " + (dir / "locked_token") + ": cannot be read (Permission denied)"), std::string::npos) << r.err;
  r = unprivileged(checking(with(good, "--spool", dir / "locked_dir/spool")));
  EXPECT_EQ(r.exit_code, to_int(exit_code::usage)) << r.err;
  EXPECT_NE(r.err.find("spool.directory: the spool: " + (dir / "locked_dir") + " is not writable (Permission denied)"), std::string::npos) << r.err;
  ::chmod((dir / "locked_dir").c_str(), 0755);
}

}  // namespace
