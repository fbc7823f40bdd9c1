// Replay of knotstream recordings (.ksr): a corpus file is compressed in the test by the
// daemon's session pipeline (as `knotstream compress` does), written to a file, and replayed as
// fast as possible. The frames must be the samples a subscriber decodes from the same records,
// within the error bound of the source file, with gaps where the source had gaps.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <variant>

#include <unistd.h>

#include "knotstream/client/sample_decoder.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/session/session_pipeline.hpp"
#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/drivers/replay_source.hpp"
#include "knotstream/drivers/source_spec.hpp"
#include "knotstream/protocol/recording.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
namespace fs = std::filesystem;
using knotstream::trajectory;

namespace {

constexpr double k_bound_mm = 2.0;

/// The bytes `knotstream compress` writes for `t`: the session pipeline's records after the
/// file header.
std::vector<std::uint8_t> compress_to_recording(const trajectory& t, double bound_mm) {
  namespace dm = knotstream::session;
  dm::pipeline_config pc;
  pc.error_bound_mm = bound_mm;
  dm::source_identity id;
  id.labels = t.labels;
  id.rate_hz = t.rate_hz;
  id.device_model = "file";
  id.device_serial = "test";
  auto rec = dm::compress_to_recording(t, pc, id);
  EXPECT_TRUE(rec.ok()) << rec.err().describe();
  return rec.ok() ? std::move(rec->bytes) : std::vector<std::uint8_t>{};
}

/// What a subscriber reconstructs from the file, frame by frame (independently of the
/// trajectory the replay builds).
std::vector<knotstream::client::decoded_frame> subscriber_frames(const std::vector<std::uint8_t>& file) {
  const auto contents = knotstream::protocol::read_recording(file);
  EXPECT_FALSE(contents.failure.has_value());
  knotstream::client::sample_decoder decoder;
  std::vector<knotstream::client::decoded_frame> frames;
  for (const auto& r : contents.records) EXPECT_TRUE(decoder.on_record(r, frames).ok());
  decoder.finish(frames);
  return frames;
}

/// A file in the test's temporary folder, removed at the end.
struct temp_file {
  explicit temp_file(const std::string& name, const std::vector<std::uint8_t>& bytes)
      : path(fs::temp_directory_path() / ("knotstream_drivers_" + std::to_string(::getpid()) + "_" + name)) {
    std::ofstream os(path, std::ios::binary | std::ios::trunc);
    os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  ~temp_file() {
    std::error_code ec;
    fs::remove(path, ec);
  }
  fs::path path;
};

std::vector<knotstream::frame> play_unpaced(kd::replay_source& src) {
  knotstream::test::recording_sink sink;
  src.start(sink);
  EXPECT_TRUE(sink.wait_for([&] { return sink.count(kd::source_event_kind::disconnected) == 1; },
                            std::chrono::seconds(60)));
  src.stop();
  std::lock_guard lock(sink.mutex());
  EXPECT_EQ(sink.events.back().message, "end of recording");
  return std::move(sink.frames);
}

trajectory load(const fs::path& p) {
  auto t = knotstream::formats::load_recording(p);
  EXPECT_TRUE(t.ok()) << t.err().describe();
  return t ? std::move(t).value() : trajectory{};
}

void expect_replay_of_ksr_matches(const fs::path& source_file) {
  const trajectory source = load(source_file);
  ASSERT_GT(source.frames, 0u);
  const auto bytes = compress_to_recording(source, k_bound_mm);
  const auto decoded = subscriber_frames(bytes);
  ASSERT_FALSE(decoded.empty());
  // Named .bin: the replay recognises the recording by its content, not its name.
  temp_file file(source_file.stem().string() + ".bin", bytes);
  auto src = kd::replay_source::from_file(file.path, {.rate_hz = 0, .paced = false, .loop = false});
  ASSERT_EQ(src->recording().rate_hz, source.rate_hz);
  ASSERT_EQ(src->recording().labels, source.labels);
  const auto frames = play_unpaced(*src);
  ASSERT_EQ(frames.size(), source.frames);

  // 1. Each frame is the subscriber's reconstruction of that frame, bit for bit.
  const std::uint64_t first = source.first_frame > 0 ? static_cast<std::uint64_t>(source.first_frame) : 0;
  std::size_t valid_samples = 0;
  for (const auto& d : decoded) {
    ASSERT_GE(d.frame, first);
    const auto i = static_cast<std::size_t>(d.frame - first);
    ASSERT_LT(i, frames.size());
    const auto& fr = frames[i];
    ASSERT_EQ(fr.counter, i);
    ASSERT_EQ(fr.marker_count(), source.marker_count());
    for (std::size_t m = 0; m < fr.marker_count(); ++m) {
      ASSERT_EQ(fr.valid(m), d.valid[m] != 0) << source_file << " frame " << i << " marker " << m;
      if (!d.valid[m]) continue;
      ASSERT_EQ(fr.positions_mm[m], d.positions_mm[m]);
      ++valid_samples;
    }
  }
  // 2. Within the bound of the source file; gaps where the source had gaps, and only there.
  double worst = 0;
  for (std::size_t f = 0; f < source.frames; ++f) {
    for (std::size_t m = 0; m < source.marker_count(); ++m) {
      ASSERT_EQ(frames[f].valid(m), source.is_valid(f, m)) << source_file << " frame " << f << " marker " << m;
      if (!source.is_valid(f, m)) {
        EXPECT_EQ(frames[f].status[m], knotstream::marker_status::occluded);
        EXPECT_TRUE(std::isnan(frames[f].positions_mm[m].x));
        continue;
      }
      worst = std::max(worst, knotstream::distance(frames[f].positions_mm[m], source.at(f, m)));
    }
  }
  EXPECT_LE(worst, k_bound_mm + 1e-9) << source_file;
  EXPECT_GT(worst, 0.0) << "a lossy codec reproduced every sample exactly: the replay did not decode";
  EXPECT_GT(valid_samples, source.frames);
  // The replayed trajectory agrees with the codec's own comparison.
  const auto err = knotstream::codec::compare(source, src->recording(), k_bound_mm);
  EXPECT_EQ(err.violations, 0u);
  EXPECT_EQ(err.validity_mismatches, 0u);
}

}  // namespace

TEST(ReplayKsr, GappyGaitRecordingPlaysAsTheSubscriberDecodesIt) {
  KNOTSTREAM_REQUIRE_CORPUS();
  // 26 markers at 50 Hz, 10 of them with gaps (up to 47 frames).
  const auto file = knotstream::test::corpus_dir() / "Eb015pi.c3d";
  const trajectory source = load(file);
  std::size_t invalid = 0;
  for (auto v : source.valid) invalid += v == 0;
  ASSERT_GT(invalid, 0u) << "the test needs a recording with gaps";
  expect_replay_of_ksr_matches(file);
}

TEST(ReplayKsr, TrcSprintPlaysAsTheSubscriberDecodesIt) {
  KNOTSTREAM_REQUIRE_CORPUS();
  expect_replay_of_ksr_matches(knotstream::test::corpus_dir() / "SprintMotion.trc");
}

TEST(ReplayKsr, PacedResampledAndLoopedLikeAC3d) {
  const trajectory source = knotstream::test::bundled_trajectory();
  const auto bytes = compress_to_recording(source, k_bound_mm);
  temp_file file("bundled.ksr", bytes);
  auto decoded = kd::load_replay_recording(file.path);
  ASSERT_TRUE(decoded.ok()) << decoded.err().describe();
  // Resampled to 1000 Hz exactly as a C3D of the decoded samples would be.
  auto up = kd::replay_source::from_file(file.path, {.rate_hz = 1000, .paced = false, .loop = false});
  const trajectory expected = kd::resample_cubic(*decoded, 1000);
  ASSERT_EQ(up->recording().frames, expected.frames);
  EXPECT_EQ(up->recording().valid, expected.valid);
  for (std::size_t i = 0; i < expected.positions_mm.size(); ++i)
    if (expected.valid[i]) {
      ASSERT_EQ(up->recording().positions_mm[i], expected.positions_mm[i]);
    }
  // Paced and looping through the source_spec the daemon uses.
  auto spec = kd::parse_source_spec("replay:" + file.path.string() + "?loop=1&paced=1");
  ASSERT_TRUE(spec.ok()) << spec.err().describe();
  auto src = kd::make_source(*spec);
  EXPECT_NE(src->describe().find("(loop)"), std::string::npos) << src->describe();
  knotstream::test::recording_sink sink;
  src->start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 12; }));
  src->stop();
  std::lock_guard lock(sink.mutex());
  for (std::size_t i = 0; i < sink.frames.size(); ++i) {
    ASSERT_EQ(sink.frames[i].counter, i);
    if (i > 0) {
      EXPECT_GE(sink.frames[i].host_time_ns, sink.frames[i - 1].host_time_ns);
    }
    for (std::size_t m = 0; m < decoded->marker_count(); ++m) {
      ASSERT_EQ(sink.frames[i].valid(m), decoded->is_valid(i, m));
      if (decoded->is_valid(i, m)) {
        EXPECT_EQ(sink.frames[i].positions_mm[m], decoded->at(i, m));
      }
    }
  }
}

TEST(ReplayKsr, CutShortOrCorruptRecordingsAreClearErrors) {
  const trajectory source = knotstream::test::bundled_trajectory();
  const auto bytes = compress_to_recording(source, k_bound_mm);
  ASSERT_EQ(kd::sniff_recording(bytes), kd::recording_kind::knotstream);
  ASSERT_TRUE(kd::decode_knotstream_recording(bytes).ok());
  // Cut at every 97th byte (inside the header, inside records): an error, never a crash.
  std::size_t cut_errors = 0;
  for (std::size_t n = 0; n < bytes.size(); n += 97) {
    auto r = kd::decode_knotstream_recording(std::span(bytes).first(n));
    if (r.ok()) continue;  // a cut on a record boundary leaves a shorter, valid session
    ++cut_errors;
    const std::string& msg = r.err().message;
    EXPECT_TRUE(msg.find("cut short") != std::string::npos || msg.find("without a DESCRIPTOR") != std::string::npos ||
                msg.find("no frames") != std::string::npos || msg.find("not a knotstream recording") != std::string::npos)
        << n << ": " << msg;
  }
  EXPECT_GT(cut_errors, bytes.size() / 97 / 2);
  {
    temp_file cut("cut.ksr", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2 + 3)));
    try {
      (void)kd::replay_source::from_file(cut.path);
      ADD_FAILURE() << "a cut-short recording was accepted";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(cut.path.string()), std::string::npos) << msg;
      EXPECT_NE(msg.find("cut short"), std::string::npos) << msg;
    }
  }
  // A flipped bit in a record: the CRC catches it and the error gives the offset.
  std::size_t corrupt_errors = 0;
  for (std::size_t at = knotstream::protocol::k_file_header_size; at < bytes.size(); at += 131) {
    auto bad = bytes;
    bad[at] ^= 0x10;
    auto r = kd::decode_knotstream_recording(bad);
    ASSERT_FALSE(r.ok()) << "flip at " << at;
    ++corrupt_errors;
    EXPECT_NE(r.err().offset, knotstream::error::k_no_offset);
    EXPECT_LE(r.err().offset, at) << r.err().describe();  // the bad record starts at or before the flip
    // A flip in a length field makes the record run past the end of the file: cut short.
    const std::string& msg = r.err().message;
    EXPECT_TRUE(msg.find("corrupt knotstream recording") != std::string::npos || msg.find("cut short") != std::string::npos)
        << msg;
  }
  EXPECT_GT(corrupt_errors, 3u);
  // A damaged header is named as such.
  auto bad_header = bytes;
  bad_header[9] ^= 0xFF;
  auto h = kd::decode_knotstream_recording(bad_header);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.err().message.find("header"), std::string::npos) << h.err().message;
}

TEST(ReplayKsr, FilesAreRecognisedByContent) {
  const std::uint8_t c3d[] = {0x02, 0x50, 0x00, 0x00};
  const std::string trc = "PathFileType\t4\t(X/Y/Z)\twalk.trc\n";
  const std::uint8_t junk[] = {'h', 'e', 'l', 'l', 'o'};
  EXPECT_EQ(kd::sniff_recording(c3d), kd::recording_kind::c3d);
  EXPECT_EQ(kd::sniff_recording(std::span(reinterpret_cast<const std::uint8_t*>(trc.data()), trc.size())),
            kd::recording_kind::trc);
  EXPECT_EQ(kd::sniff_recording(junk), kd::recording_kind::unknown);
  // The bundled C3D under another name still plays.
  std::ifstream in(knotstream::test::bundled_recording(), std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  temp_file renamed("bundled.dat", bytes);
  auto t = kd::load_replay_recording(renamed.path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  EXPECT_EQ(t->frames, knotstream::test::bundled_trajectory().frames);
  temp_file neither("junk.ksr", std::vector<std::uint8_t>(std::begin(junk), std::end(junk)));
  auto j = kd::load_replay_recording(neither.path);
  ASSERT_FALSE(j.ok());
  EXPECT_NE(j.err().message.find("not a knotstream recording"), std::string::npos) << j.err().message;
}
