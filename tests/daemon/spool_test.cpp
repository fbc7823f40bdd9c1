#include "knotstream/daemon/spool.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <filesystem>
#include <set>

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

// A disk that stays full (issue #18, item 17): each SYNC opens a new file, but nothing can be
// written to it. The spool stays unhealthy until a write succeeds (it used to report healthy,
// and the daemon "writing again", as soon as the new file was created), and no file without a
// record of its own is left behind (it left one empty file per SYNC). What it lost is counted.
TEST(Spool, AFullDiskLeavesNoEmptyFileAndStaysUnhealthyUntilAWriteSucceeds) {
  const auto dir = temp_dir("stays-full");
  ::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  ::getrlimit(RLIMIT_FSIZE, &old);
  std::uint64_t appended = 0;
  std::set<std::uint64_t> on_disk_expected;
  {
    spool s(dir, 1u << 30, 3600s, "t");
    fake_session f;
    const auto now = std::chrono::steady_clock::now();
    auto add = [&](const logged_record& r) {
      s.append(r, now);
      ++appended;
    };
    add(f.descriptor());
    add(f.sync());
    for (int j = 0; j < 5; ++j) add(f.knots(100));
    s.flush();
    ASSERT_TRUE(s.status().healthy);
    for (std::uint64_t q = 0; q < appended; ++q) on_disk_expected.insert(q);
    // The disk is full: not a byte more (a new file's header does not fit; 10 bytes: a few do).
    for (const rlim_t limit : {rlim_t{0}, rlim_t{10}, rlim_t{0}}) {
      rlimit full = old;
      full.rlim_cur = limit;
      ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &full), 0);
      add(f.sync());
      for (int j = 0; j < 3; ++j) add(f.knots(100));
      s.flush();
      EXPECT_FALSE(s.status().healthy) << "limit " << limit;
      ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
      // Between flushes (STATS, the daemon's sweep): still unhealthy.
      add(f.knots(100));
      EXPECT_FALSE(s.status().healthy) << "limit " << limit;
    }
    EXPECT_EQ(s.status().files, 1u);
    EXPECT_GE(s.status().write_errors, 3u);
    EXPECT_EQ(s.status().records_lost, appended - on_disk_expected.size());
    // Room again: healthy at the next SYNC's first write, not before.
    const auto sync_seq = f.seq;
    add(f.sync());
    EXPECT_FALSE(s.status().healthy);
    for (int j = 0; j < 3; ++j) add(f.knots(100));
    for (std::uint64_t q = sync_seq; q < appended; ++q) on_disk_expected.insert(q);
    s.flush();
    EXPECT_TRUE(s.status().healthy);
    EXPECT_EQ(s.status().files, 2u);
    EXPECT_EQ(s.status().records_lost, appended - on_disk_expected.size());
    s.close();
  }
  // Two files, each with its DESCRIPTOR and records of its own; together exactly the records
  // not reported lost.
  std::size_t files = 0;
  std::set<std::uint64_t> on_disk;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    auto c = read_file(e.path());
    EXPECT_FALSE(c.failure.has_value()) << e.path() << ": " << c.failure->describe();
    EXPECT_EQ(c.discarded_bytes, 0u) << e.path();
    bool descriptor = false;
    std::size_t own = 0;
    for (const auto& r : c.records) {
      descriptor |= std::holds_alternative<protocol::descriptor>(r.body);
      own += std::holds_alternative<protocol::knots>(r.body);
      if (auto q = protocol::session_seq(r.body)) on_disk.insert(*q);
    }
    EXPECT_TRUE(descriptor) << e.path() << " has no DESCRIPTOR";
    EXPECT_GT(own, 0u) << e.path() << " holds no record of its own";
  }
  EXPECT_EQ(files, 2u);
  EXPECT_EQ(on_disk, on_disk_expected);
  std::filesystem::remove_all(dir);
}

TEST(Spool, UnusableDirectoryIsAStartupError) {
  EXPECT_THROW(spool("/proc/knotstream-no-such-dir", 1 << 20, 3600s, "t"), std::runtime_error);
}

}  // namespace
}  // namespace knotstream::daemon
