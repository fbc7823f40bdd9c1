// The knotstream-sim program itself: prints its tty, answers identify on it.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/packet_decoder.hpp"

namespace kp = knotstream::packets;

TEST(SimProgram, PrintsItsTtyAndAnswersIdentify) {
  int out_pipe[2];
  ASSERT_EQ(::pipe(out_pipe), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out_pipe[1], 1);
    ::close(out_pipe[0]);
    ::execl(KNOTSTREAM_SIM_EXE, KNOTSTREAM_SIM_EXE, "--quiet", "--serial", "PROG1", "--markers", "104",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  std::string line;
  char ch;
  pollfd p{out_pipe[0], POLLIN, 0};
  while (::poll(&p, 1, 5000) > 0 && ::read(out_pipe[0], &ch, 1) == 1 && ch != '\n') line += ch;
  ::close(out_pipe[0]);
  ASSERT_EQ(line.rfind("/dev/pts/", 0), 0u) << line;

  const int fd = ::open(line.c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(fd, 0);
  termios t{};
  ::tcgetattr(fd, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(fd, TCSANOW, &t);
  std::vector<std::uint8_t> cmd;
  kp::append_command(cmd, kp::msg_id::identify, 9);
  ASSERT_EQ(::write(fd, cmd.data(), cmd.size()), static_cast<ssize_t>(cmd.size()));
  kp::packet_decoder d;
  std::optional<kp::identity> id;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!id && std::chrono::steady_clock::now() < deadline) {
    pollfd q{fd, POLLIN, 0};
    if (::poll(&q, 1, 100) <= 0) continue;
    std::uint8_t buf[1024];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    d.feed(std::span(buf, static_cast<std::size_t>(n)));
    while (auto pk = d.next()) {
      if (pk->id == kp::msg_id::identify_reply && pk->seq == 9) {
        auto r = kp::parse_identify_reply(pk->payload);
        if (r) id = *r;
      }
    }
  }
  ::close(fd);
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(id.has_value());
  EXPECT_EQ(id->serial, "PROG1");
  ASSERT_EQ(id->labels.size(), 104u);  // --markers: the 18 of the recording, repeated
  EXPECT_EQ(id->labels[18].substr(id->labels[18].size() - 2), "_1");
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(SimProgram, WritesTheFaultLogItInjected) {
  const std::string log = ::testing::TempDir() + "knotstream-sim-faults-" + std::to_string(::getpid()) + ".log";
  int out_pipe[2];
  ASSERT_EQ(::pipe(out_pipe), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out_pipe[1], 1);
    ::close(out_pipe[0]);
    ::execl(KNOTSTREAM_SIM_EXE, KNOTSTREAM_SIM_EXE, "--quiet", "--autostart", "--rate", "1000", "--drop", "0.2",
            "--fault-after", "0", "--seed", "3", "--fault-log", log.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  std::string line;
  char ch;
  pollfd p{out_pipe[0], POLLIN, 0};
  while (::poll(&p, 1, 5000) > 0 && ::read(out_pipe[0], &ch, 1) == 1 && ch != '\n') line += ch;
  ::close(out_pipe[0]);
  ASSERT_EQ(line.rfind("/dev/pts/", 0), 0u) << line;
  // Read the stream for a while (a few hundred frames at 1000 Hz), then stop the program.
  const int fd = ::open(line.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  kp::packet_decoder d;
  std::size_t frames = 0;
  while (frames < 200) {
    pollfd q{fd, POLLIN, 0};
    if (::poll(&q, 1, 2000) <= 0) break;
    std::uint8_t buf[4096];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) continue;
    d.feed(std::span(buf, static_cast<std::size_t>(n)));
    while (auto pk = d.next()) frames += pk->id == kp::msg_id::frame;
  }
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(fd);
  EXPECT_GE(frames, 200u);
  std::FILE* f = std::fopen(log.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char text[256];
  std::size_t drops = 0, other = 0;
  while (std::fgets(text, sizeof text, f)) (std::string(text).rfind("drop ", 0) == 0 ? drops : other) += 1;
  std::fclose(f);
  std::remove(log.c_str());
  EXPECT_GT(drops, 20u);  // 20 % of the frames sent
  EXPECT_EQ(other, 0u);
  EXPECT_EQ(d.stats().crc_failures, 0u);
}
