// Replay of knotstream recordings (.ksr): a corpus file is compressed in the test by the
// daemon's session pipeline (as `knotstream compress` does), written to a file, and replayed as
// fast as possible. The frames must be the samples a subscriber decodes from the same records,
// within the error bound of the source file, with gaps where the source had gaps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <variant>

#include <unistd.h>

#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/codec/compress.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/drivers/replay_source.hpp"
#include "knotstream/drivers/source_spec.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/files.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;
namespace fs = std::filesystem;
using knotstream::trajectory;

namespace {

constexpr double k_bound_mm = 2.0;

/// The bytes `knotstream compress` writes for `t`: the session pipeline's records after the
/// file header, in format version `version` (the tests that cut a file at its records' edges
/// walk version 1's layout).
std::vector<std::uint8_t> compress_to_recording(const trajectory& t, double bound_mm, std::uint16_t version = 2) {
  namespace dm = knotstream::session;
  dm::pipeline_config pc;
  pc.error_bound_mm = bound_mm;
  dm::source_identity id;
  id.labels = t.labels;
  id.rate_hz = t.rate_hz;
  id.device_model = "file";
  id.device_serial = "test";
  knotstream::protocol::recording_options file;
  file.version = version;
  auto rec = dm::compress_to_recording(t, pc, id, file);
  EXPECT_TRUE(rec.ok()) << rec.err().describe();
  return rec.ok() ? std::move(rec->bytes) : std::vector<std::uint8_t>{};
}

/// What a subscriber reconstructs from the file, frame by frame (independently of the
/// trajectory the replay builds).
std::vector<knotstream::session::decoded_frame> subscriber_frames(const std::vector<std::uint8_t>& file) {
  const auto contents = knotstream::protocol::read_recording(file);
  EXPECT_FALSE(contents.failure.has_value());
  knotstream::session::sample_decoder decoder;
  std::vector<knotstream::session::decoded_frame> frames;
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

namespace {

/// Where each record of a whole recording starts, walking the length fields (docs/protocol.md
/// §3.2: a record is its body length + 12 bytes), and the type of each.
struct record_layout {
  std::vector<std::size_t> starts;
  std::vector<std::uint16_t> types;
  /// The record that holds byte `at` (at ≥ the file header).
  [[nodiscard]] std::size_t holding(std::size_t at) const {
    std::size_t i = 0;
    while (i + 1 < starts.size() && starts[i + 1] <= at) ++i;
    return i;
  }
  [[nodiscard]] std::size_t find(std::uint16_t type) const {
    for (std::size_t i = 0; i < types.size(); ++i)
      if (types[i] == type) return i;
    ADD_FAILURE() << "no record of type " << type;
    return 0;
  }
};

std::uint32_t le32_at(const std::vector<std::uint8_t>& b, std::size_t at) {
  return std::uint32_t{b[at]} | std::uint32_t{b[at + 1]} << 8 | std::uint32_t{b[at + 2]} << 16 |
         std::uint32_t{b[at + 3]} << 24;
}

record_layout layout_of(const std::vector<std::uint8_t>& file) {
  record_layout l;
  std::size_t p = knotstream::protocol::k_file_header_size;
  while (p + 8 <= file.size()) {
    l.starts.push_back(p);
    l.types.push_back(static_cast<std::uint16_t>(file[p] | file[p + 1] << 8));
    p += 12 + le32_at(file, p + 4);
  }
  EXPECT_EQ(p, file.size()) << "the records do not tile the file";
  return l;
}

/// Every row of `prefix` equals the same row of `whole`: validity and positions, bit for bit.
void expect_prefix_of(const trajectory& prefix, const trajectory& whole, const std::string& what) {
  ASSERT_LE(prefix.frames, whole.frames) << what;
  ASSERT_EQ(prefix.labels, whole.labels) << what;
  ASSERT_EQ(prefix.rate_hz, whole.rate_hz) << what;
  ASSERT_EQ(prefix.first_frame, whole.first_frame) << what;
  for (std::size_t f = 0; f < prefix.frames; ++f)
    for (std::size_t m = 0; m < prefix.marker_count(); ++m) {
      ASSERT_EQ(prefix.is_valid(f, m), whole.is_valid(f, m)) << what << " frame " << f << " marker " << m;
      if (prefix.is_valid(f, m)) {
        ASSERT_EQ(prefix.at(f, m), whole.at(f, m)) << what << " frame " << f << " marker " << m;
      }
    }
}

std::vector<std::uint8_t> prefix_of(const std::vector<std::uint8_t>& bytes, std::size_t n) {
  return {bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)};
}

constexpr std::uint16_t k_descriptor = 0x0010, k_knots = 0x0011, k_end = 0x000A;

}  // namespace

TEST(ReplayKsr, CutShortRecordingReplaysItsCompletePrefixAndSaysWhere) {
  KNOTSTREAM_REQUIRE_CORPUS();
  // 26 markers at 50 Hz with gaps, compressed as `knotstream compress` does.
  const trajectory source = load(knotstream::test::corpus_dir() / "Eb015pi.c3d");
  const auto bytes = compress_to_recording(source, k_bound_mm, 1);
  const record_layout layout = layout_of(bytes);
  std::optional<kd::recording_cut> cut;
  auto whole = kd::decode_knotstream_recording(bytes, &cut);
  ASSERT_TRUE(whole.ok()) << whole.err().describe();
  ASSERT_FALSE(cut.has_value()) << cut->describe();
  ASSERT_EQ(whole->frames, source.frames);

  // Cuts: inside a record header, inside a KNOTS body, one byte short of a record's end, on a
  // record boundary before the END (no END), inside the END, and spread over the file.
  const std::size_t knots = layout.find(k_knots), end = layout.find(k_end);
  ASSERT_GT(end, knots + 20) << "the test needs a recording of many KNOTS records";
  std::vector<std::size_t> offsets;
  for (std::size_t i : {knots + 5, (knots + end) / 2, end - 2}) {
    const std::size_t at = layout.starts[i], next = layout.starts[i + 1];
    offsets.insert(offsets.end(), {at + 3, at + 8 + (next - at - 12) / 2, next - 1, next});
  }
  offsets.insert(offsets.end(), {layout.starts[end], layout.starts[end] + 9});
  for (int percent : {10, 30, 50, 70, 90}) offsets.push_back(bytes.size() * percent / 100);
  std::sort(offsets.begin(), offsets.end());

  std::uint64_t previous_frames = 0;
  for (const std::size_t n : offsets) {
    const std::string what = "cut at byte " + std::to_string(n) + " of " + std::to_string(bytes.size());
    const std::size_t held = layout.holding(n);
    // The complete records end where the record holding byte n starts (or at n, on a boundary).
    const std::size_t complete = layout.starts[held] == n ? n : layout.starts[held];
    const auto cut_bytes = prefix_of(bytes, n);
    auto r = kd::decode_knotstream_recording(cut_bytes, &cut);
    ASSERT_TRUE(r.ok()) << what << ": " << r.err().describe();
    ASSERT_TRUE(cut.has_value()) << what << ": a file cut short was taken as whole";
    EXPECT_EQ(cut->at_byte, complete) << what;
    EXPECT_EQ(cut->discarded_bytes, n - complete) << what;
    EXPECT_EQ(cut->frames, r->frames) << what;
    const std::string text = cut->describe();
    EXPECT_NE(text.find("cut short at byte " + std::to_string(complete)), std::string::npos) << text;
    EXPECT_NE(text.find(std::to_string(r->frames) + " frames recovered"), std::string::npos) << text;
    EXPECT_NE(text.find(n == complete ? "no END" : "incomplete record"), std::string::npos) << text;
    // The frames kept are the uncut replay's first frames, exactly; no frame is lost that the
    // records before the cut made final, so a longer prefix never recovers fewer.
    EXPECT_LT(r->frames, whole->frames) << what;
    EXPECT_GE(r->frames, previous_frames) << what;
    previous_frames = r->frames;
    expect_prefix_of(*r, *whole, what);
    // Without `cut` the caller cannot be told: the same file is an error saying so.
    auto strict = kd::decode_knotstream_recording(cut_bytes);
    ASSERT_FALSE(strict.ok()) << what;
    EXPECT_EQ(strict.err().offset, complete) << strict.err().describe();
    EXPECT_NE(strict.err().message.find("cut short at byte " + std::to_string(complete)), std::string::npos)
        << strict.err().message;
  }
  EXPECT_GT(previous_frames, whole->frames / 2);

  // After the END, the session is whole: a record cut short after it (here a STATS header that
  // claims 100 bytes, 3 of them written) loses no frame, but is still reported.
  auto after_end = bytes;
  after_end.insert(after_end.end(), {0x0C, 0x00, 0x00, 0x00, 100, 0x00, 0x00, 0x00, 1, 2, 3});
  auto tail = kd::decode_knotstream_recording(after_end, &cut);
  ASSERT_TRUE(tail.ok()) << tail.err().describe();
  ASSERT_TRUE(cut.has_value());
  EXPECT_EQ(cut->at_byte, bytes.size());
  EXPECT_EQ(cut->discarded_bytes, 11u);
  EXPECT_EQ(tail->frames, whole->frames);
  expect_prefix_of(*tail, *whole, "a record cut after the END");
  // Nothing to replay: cut inside the file header, or before any frame was final.
  auto in_header = kd::decode_knotstream_recording(prefix_of(bytes, 10), &cut);
  ASSERT_FALSE(in_header.ok());
  EXPECT_NE(in_header.err().message.find("cut short inside its 16-byte header"), std::string::npos);
  const std::size_t descriptor_end = layout.starts[layout.find(k_descriptor) + 1];
  auto no_frame = kd::decode_knotstream_recording(prefix_of(bytes, descriptor_end + 4), &cut);
  ASSERT_FALSE(no_frame.ok());
  EXPECT_NE(no_frame.err().message.find("no frame is complete before it"), std::string::npos)
      << no_frame.err().message;
  EXPECT_EQ(no_frame.err().offset, descriptor_end);
}

TEST(ReplayKsr, CutShortFilePlaysItsPrefixWithAWarning) {
  KNOTSTREAM_REQUIRE_CORPUS();
  const trajectory source = load(knotstream::test::corpus_dir() / "SprintMotion.trc");
  const auto bytes = compress_to_recording(source, k_bound_mm, 1);
  const record_layout layout = layout_of(bytes);
  temp_file whole_file("sprint_whole.ksr", bytes);
  auto whole = kd::replay_source::from_file(whole_file.path, {.rate_hz = 0, .paced = false, .loop = false});
  EXPECT_FALSE(whole->cut().has_value());
  EXPECT_TRUE(whole->warnings().empty());
  // As a crashed daemon leaves its spool: the last record half written.
  const std::size_t last_knots = [&] {
    std::size_t i = layout.find(k_end);
    while (layout.types[i] != k_knots) --i;
    return i - layout.types.size() / 3;
  }();
  const std::size_t n = layout.starts[last_knots] + 20;
  temp_file cut_file("sprint_cut.ksr", prefix_of(bytes, n));
  auto src = kd::replay_source::from_file(cut_file.path, {.rate_hz = 0, .paced = false, .loop = false});
  ASSERT_TRUE(src->cut().has_value());
  EXPECT_EQ(src->cut()->at_byte, layout.starts[last_knots]);
  EXPECT_EQ(src->cut()->discarded_bytes, 20u);
  EXPECT_EQ(src->cut()->frames, src->recording().frames);
  const auto warnings = src->warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("sprint_cut.ksr"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("cut short at byte " + std::to_string(layout.starts[last_knots])), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[0].find(std::to_string(src->recording().frames) + " frames recovered"), std::string::npos)
      << warnings[0];
  // The frames played are the whole file's first frames.
  const auto frames = play_unpaced(*src);
  const auto all = play_unpaced(*whole);
  ASSERT_EQ(frames.size(), src->recording().frames);
  ASSERT_LT(frames.size(), all.size());
  ASSERT_GT(frames.size(), all.size() / 3);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].counter, all[i].counter);
    ASSERT_EQ(frames[i].status, all[i].status) << "frame " << i;
    for (std::size_t m = 0; m < frames[i].marker_count(); ++m)
      if (frames[i].valid(m)) {
        ASSERT_EQ(frames[i].positions_mm[m], all[i].positions_mm[m]) << "frame " << i << " marker " << m;
      }
  }
  EXPECT_TRUE(src->played_through());
  // The emulator's path (no `cut` asked for) refuses it, saying why and naming the file.
  auto strict = kd::load_replay_recording(cut_file.path);
  ASSERT_FALSE(strict.ok());
  EXPECT_NE(strict.err().message.find(cut_file.path.string()), std::string::npos) << strict.err().message;
  EXPECT_NE(strict.err().message.find("cut short"), std::string::npos) << strict.err().message;
}

TEST(ReplayKsr, BadBytesInTheMiddleAreAnErrorAtTheirRecord) {
  const trajectory source = knotstream::test::bundled_trajectory();
  const auto bytes = compress_to_recording(source, k_bound_mm, 1);
  ASSERT_EQ(kd::sniff_recording(bytes), kd::recording_kind::knotstream);
  const record_layout layout = layout_of(bytes);
  const std::size_t last = layout.starts.size() - 1;
  std::optional<kd::recording_cut> cut;
  // A flipped bit anywhere in a record but the last: the CRC (or, for a length that now runs
  // past the end of the file, the complete records after it) shows bad bytes, not a cut; the
  // error's offset is where that record starts. Never a replay of the part before it.
  std::size_t corrupt_errors = 0;
  for (std::size_t at = knotstream::protocol::k_file_header_size; at < layout.starts[last]; at += 37) {
    auto bad = bytes;
    bad[at] ^= 0x10;
    auto r = kd::decode_knotstream_recording(bad, &cut);
    ASSERT_FALSE(r.ok()) << "flip at " << at << " replayed as " << (cut ? cut->describe() : "whole");
    ++corrupt_errors;
    EXPECT_EQ(r.err().offset, layout.starts[layout.holding(at)]) << "flip at " << at << ": " << r.err().describe();
    EXPECT_NE(r.err().message.find("corrupt knotstream recording"), std::string::npos) << r.err().message;
  }
  EXPECT_GT(corrupt_errors, 100u);
  // A length field damaged to claim 8 MiB more, in the middle: it runs past the end of the file
  // like a record cut short, but complete records follow it.
  const std::size_t mid = layout.starts[layout.starts.size() / 2];
  auto long_length = bytes;
  long_length[mid + 6] ^= 0x80;
  auto r = kd::decode_knotstream_recording(long_length, &cut);
  ASSERT_FALSE(r.ok()) << (cut ? cut->describe() : "whole");
  EXPECT_EQ(r.err().offset, mid);
  EXPECT_NE(r.err().message.find("a damaged length, not a cut"), std::string::npos) << r.err().message;
  EXPECT_NE(r.err().message.find("a complete record starts at byte " + std::to_string(layout.starts[layout.starts.size() / 2 + 1])),
            std::string::npos)
      << r.err().message;
  // Junk over a run of bytes in the middle.
  auto junk = bytes;
  for (std::size_t i = 0; i < 40; ++i) junk[mid + 3 + i] = static_cast<std::uint8_t>(0xA5 ^ i);
  auto j = kd::decode_knotstream_recording(junk, &cut);
  ASSERT_FALSE(j.ok());
  EXPECT_EQ(j.err().offset, mid) << j.err().describe();
  // The same damage to the last record's length cannot be told from a cut: nothing follows it.
  auto last_length = bytes;
  last_length[layout.starts[last] + 6] ^= 0x80;
  auto l = kd::decode_knotstream_recording(last_length, &cut);
  ASSERT_TRUE(l.ok()) << l.err().describe();
  ASSERT_TRUE(cut.has_value());
  EXPECT_EQ(cut->at_byte, layout.starts[last]);
  // A damaged header is named as such.
  auto bad_header = bytes;
  bad_header[9] ^= 0xFF;
  auto h = kd::decode_knotstream_recording(bad_header, &cut);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.err().message.find("header"), std::string::npos) << h.err().message;
  // A corrupt file given to from_file: an error naming the file and the byte.
  temp_file corrupt("corrupt.ksr", long_length);
  try {
    (void)kd::replay_source::from_file(corrupt.path);
    ADD_FAILURE() << "a corrupt recording was replayed";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(corrupt.path.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("(at byte " + std::to_string(mid) + ")"), std::string::npos) << msg;
  }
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
  const auto bytes = knotstream::test::read_bytes(knotstream::test::bundled_recording());
  temp_file renamed("bundled.dat", bytes);
  auto t = kd::load_replay_recording(renamed.path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  EXPECT_EQ(t->frames, knotstream::test::bundled_trajectory().frames);
  temp_file neither("junk.ksr", std::vector<std::uint8_t>(std::begin(junk), std::end(junk)));
  auto j = kd::load_replay_recording(neither.path);
  ASSERT_FALSE(j.ok());
  EXPECT_NE(j.err().message.find("not a knotstream recording"), std::string::npos) << j.err().message;
}
