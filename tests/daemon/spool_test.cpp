#include "knotstream/daemon/spool.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <filesystem>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/files.hpp"

namespace knotstream::daemon {
namespace {

using namespace std::chrono_literals;

// A small valid session: DESCRIPTOR, then SYNC + KNOTS in a pattern, as the pipeline makes them.
struct fake_session {
  protocol::session_id id{1, 2, 3};
  std::uint64_t seq = 0;
  std::uint64_t frame = 0;
  logged_record make(const protocol::message& m, record_kind k) {
    auto b = protocol::encode_record(m);
    EXPECT_TRUE(b.ok());
    return logged_record{seq++, k, {}, 0, std::make_shared<const std::vector<std::uint8_t>>(std::move(*b))};
  }
  logged_record descriptor() {
    protocol::descriptor d;
    d.seq = seq;
    d.session = id;
    d.epoch = 1;
    d.rate_hz = 100;
    d.labels = {"a", "b"};
    d.codec_descriptor = {1, 2, 3};
    return make(d, record_kind::descriptor);
  }
  logged_record sync() { return make(protocol::sync{seq, 1, frame, {9, 9}}, record_kind::sync); }
  logged_record knots(std::size_t n) {
    protocol::knots k{seq, 1, frame, frame + 10, std::vector<std::uint8_t>(n, 0x42)};
    frame += 10;
    return make(k, record_kind::data);
  }
};

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("knotstream-spool-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

protocol::recording_contents read_file(const std::filesystem::path& p) {
  return protocol::read_recording(test::read_bytes(p));
}

TEST(Spool, RotatesAtSyncPointsAndEveryFileReadsOnItsOwn) {
  const auto dir = temp_dir("rotate");
  std::vector<logged_record> all;
  {
    spool s(dir, 2000, 3600s, "t");
    fake_session f;
    const auto now = std::chrono::steady_clock::now();
    all.push_back(f.descriptor());
    for (int i = 0; i < 10; ++i) {
      all.push_back(f.sync());
      for (int j = 0; j < 5; ++j) all.push_back(f.knots(100));
    }
    for (const auto& r : all) s.append(r, now);
    s.flush();
    EXPECT_TRUE(s.status().healthy);
    EXPECT_GE(s.status().files, 3u);
    // Every record can be read back from the spool, byte for byte.
    std::vector<std::uint8_t> back;
    std::uint64_t seq = 0;
    while (seq < all.size()) {
      const auto next = s.read(seq, 1000, back);
      ASSERT_GT(next, seq);
      seq = next;
    }
    std::vector<std::uint8_t> expected;
    for (const auto& r : all) expected.insert(expected.end(), r.bytes->begin(), r.bytes->end());
    EXPECT_EQ(back, expected);
    s.close();
  }
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    auto c = read_file(e.path());
    EXPECT_FALSE(c.failure.has_value()) << e.path() << ": " << c.failure->describe();
    EXPECT_EQ(c.discarded_bytes, 0u);
    ASSERT_GE(c.records.size(), 2u);
    EXPECT_TRUE(std::holds_alternative<protocol::descriptor>(c.records[0].body));
    ++files;
  }
  EXPECT_GE(files, 3u);
  std::filesystem::remove_all(dir);
}

TEST(Spool, DiskFullIsReportedCaptureGoesOnAndTheSpoolRecoversAtTheNextSync) {
  const auto dir = temp_dir("full");
  // A file size limit stands in for a full disk: write(2) fails with EFBIG instead of ENOSPC.
  ::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  ::getrlimit(RLIMIT_FSIZE, &old);
  spool s(dir, 1u << 30, 3600s, "t");
  fake_session f;
  const auto now = std::chrono::steady_clock::now();
  rlimit tight = old;
  tight.rlim_cur = 3000;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &tight), 0);
  s.append(f.descriptor(), now);
  s.append(f.sync(), now);
  for (int j = 0; j < 40; ++j) s.append(f.knots(100), now);
  s.flush();
  EXPECT_FALSE(s.status().healthy);
  EXPECT_GE(s.status().write_errors, 1u);
  EXPECT_FALSE(s.status().last_error.empty());
  EXPECT_GT(s.status().records_lost, 0u);
  // Records keep coming (capture continues) and are counted as lost until the next SYNC.
  for (int j = 0; j < 5; ++j) s.append(f.knots(100), now);
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
  const auto sync_seq = f.seq;
  s.append(f.sync(), now);
  for (int j = 0; j < 5; ++j) s.append(f.knots(100), now);
  s.flush();
  EXPECT_TRUE(s.status().healthy);
  EXPECT_TRUE(s.holds(sync_seq));
  EXPECT_FALSE(s.holds(sync_seq - 1));
  s.close();
  // Both files read without corruption; the first one just ends early.
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    auto c = read_file(e.path());
    EXPECT_FALSE(c.failure.has_value()) << c.failure->describe();
    ++files;
  }
  EXPECT_EQ(files, 2u);
  std::filesystem::remove_all(dir);
}

TEST(Spool, UnusableDirectoryIsAStartupError) {
  EXPECT_THROW(spool("/proc/knotstream-no-such-dir", 1 << 20, 3600s, "t"), std::runtime_error);
}

}  // namespace
}  // namespace knotstream::daemon
