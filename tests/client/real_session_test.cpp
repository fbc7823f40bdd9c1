// A real session end to end: the bundled recording is compressed by the codec's stream encoder,
// carried in protocol records through a recording file on disk and through a byte stream, then
// decoded back to frames. Records survive both paths identically and every sample comes back
// within the error bound, with gaps where the source had gaps.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <memory>

#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/codec/stream_encoder.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/corpus.hpp"

namespace knotstream::client {
namespace {

namespace proto = knotstream::protocol;

constexpr double k_bound = 0.5;

std::vector<proto::message> encode_session(const trajectory& t, codec::encoder_stats& stats) {
  codec::encoder_config cfg;
  cfg.error_bound_mm = k_bound;
  cfg.rate_hz = t.rate_hz;
  cfg.channel_count = std::uint32_t(t.marker_count());
  cfg.first_frame_number = t.first_frame;
  auto enc = codec::stream_encoder::create(cfg);
  EXPECT_TRUE(enc.ok()) << enc.err().describe();
  std::vector<proto::message> out;
  std::uint64_t seq = 1000;
  proto::descriptor d;
  d.seq = seq++;
  d.session.fill(0x5A);
  d.epoch = 1;
  d.rate_hz = t.rate_hz;
  d.first_frame = 0;
  d.error_bound_mm = k_bound;
  d.device_model = "bundled recording";
  d.labels = t.labels;
  d.codec_descriptor = codec::serialize(enc->descriptor());
  out.emplace_back(d);
  auto add = [&](std::vector<codec::batch>& batches) {
    for (auto& b : batches) {
      out.emplace_back(proto::knots{seq++, 1, std::uint64_t(b.first_frame), std::uint64_t(b.last_frame + 1),
                                    std::move(b.payload)});
      for (const auto& g : b.gaps)
        out.emplace_back(proto::gap{seq++, 1, std::uint16_t(g.channel), std::uint64_t(g.first), std::uint64_t(g.last + 1)});
    }
    batches.clear();
  };
  const auto sync_every = std::max<std::size_t>(1, std::size_t(t.rate_hz));
  std::vector<codec::batch> batches;
  const std::size_t m = t.marker_count();
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (f > 0 && f % sync_every == 0)
      out.emplace_back(proto::sync{seq++, 1, std::uint64_t(f), enc->sync_state()});
    const std::span<const vec3> pos(t.positions_mm.data() + f * m, m);
    const std::span<const std::uint8_t> valid(t.valid.data() + f * m, m);
    EXPECT_TRUE(enc->push(std::int64_t(f), pos, valid, batches).ok());
    add(batches);
  }
  enc->finish(batches);
  add(batches);
  stats = enc->stats();
  out.emplace_back(proto::end{seq++, proto::end_reason::source_ended, t.frames, 0, stats.batches, stats.payload_bytes});
  return out;
}

TEST(RealSession, BundledRecordingThroughFileAndStream) {
  const auto path = knotstream::test::bundled_recording();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "bundled recording missing: " << path;
  auto t = formats::load_recording(path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  codec::encoder_stats stats;
  const auto session = encode_session(*t, stats);

  // Path 1: a recording file on disk.
  const auto file = std::filesystem::temp_directory_path() / "knotstream_real_session_test.ksr";
  {
    recording_file_writer w;
    ASSERT_TRUE(w.create(file).ok());
    for (const auto& m : session) ASSERT_TRUE(w.append(m).ok());
    ASSERT_TRUE(w.close().ok());
  }
  std::vector<proto::record> from_file;
  auto summary = read_recording_file(file, [&](const proto::record& r) { from_file.push_back(r); });
  std::filesystem::remove(file);
  ASSERT_TRUE(summary.ok());
  ASSERT_FALSE(summary->corruption);
  ASSERT_EQ(from_file.size(), session.size() + 1);  // + INDEX
  for (std::size_t i = 0; i < session.size(); ++i) {
    // A version 2 file writes a SYNC of a reader in step bare: its state left out.
    const auto* bare = std::get_if<proto::sync>(&from_file[i].body);
    if (bare != nullptr && bare->state.empty()) {
      const auto& y = std::get<proto::sync>(session[i]);
      ASSERT_TRUE(bare->seq == y.seq && bare->frame == y.frame) << i;
      continue;
    }
    ASSERT_TRUE(from_file[i].body == session[i]) << i;
  }

  // Path 2: a byte stream fed in TCP-sized pieces.
  std::vector<std::uint8_t> bytes;
  proto::encode_preamble(bytes);
  for (const auto& m : session) ASSERT_TRUE(proto::encode(m, bytes).ok());
  proto::record_decoder dec;
  std::vector<proto::record> from_stream;
  for (std::size_t at = 0; at < bytes.size(); at += 1448)
    ASSERT_EQ(dec.feed(std::span(bytes).subspan(at, std::min<std::size_t>(1448, bytes.size() - at)), from_stream).status,
              proto::decode_status::need_more);
  ASSERT_EQ(from_stream.size(), session.size());
  for (std::size_t i = 0; i < session.size(); ++i) ASSERT_TRUE(from_stream[i].body == session[i]) << i;

  // Decode the frames and compare with the source.
  session::sample_decoder sd;
  std::vector<session::decoded_frame> frames;
  for (const auto& r : from_file) ASSERT_TRUE(sd.on_record(r, frames).ok());
  sd.finish(frames);
  ASSERT_EQ(frames.size(), t->frames);
  std::size_t checked = 0;
  for (std::size_t f = 0; f < t->frames; ++f) {
    ASSERT_EQ(frames[f].frame, f);
    for (std::size_t c = 0; c < t->marker_count(); ++c) {
      if (!t->is_valid(f, c)) {
        ASSERT_EQ(frames[f].valid[c], 0) << "frame " << f << " marker " << c;
        continue;
      }
      if (stats.out_of_range == 0) {
        ASSERT_EQ(frames[f].valid[c], 1) << "frame " << f << " marker " << c;
      }
      if (frames[f].valid[c]) {
        ASSERT_LE(distance(frames[f].positions_mm[c], t->at(f, c)), k_bound + 1e-9) << "frame " << f << " marker " << c;
        ++checked;
      }
    }
  }
  const double raw_bytes = double(t->frames * t->marker_count()) * 3 * sizeof(float);
  std::printf("real session: %zu frames x %zu markers, %zu samples checked, %zu records, %zu stream bytes "
              "(ratio vs float32 xyz: %.1f)\n",
              t->frames, t->marker_count(), checked, session.size(), bytes.size(), raw_bytes / double(bytes.size()));
}


// A disk the test controls: it takes bytes up to its capacity, and fails the next `refuse` writes
// outright (nothing written), as a disk that is full, or a device that errs.
struct fake_disk {
  std::vector<std::uint8_t> bytes;
  std::size_t capacity = std::numeric_limits<std::size_t>::max();
  int refuse = 0;
  std::uint64_t writes_failed = 0;
};

class fake_sink final : public byte_sink {
 public:
  explicit fake_sink(std::shared_ptr<fake_disk> d) : d_(std::move(d)) {}
  write_result write(std::span<const std::uint8_t> b) override {
    write_result r;
    if (d_->refuse > 0) {
      --d_->refuse;
      ++d_->writes_failed;
      r.failure = make_error("writing fake: Input/output error");
      return r;
    }
    r.written = std::min(b.size(), d_->capacity - std::min(d_->capacity, d_->bytes.size()));
    d_->bytes.insert(d_->bytes.end(), b.begin(), b.begin() + std::ptrdiff_t(r.written));
    if (r.written < b.size()) {
      ++d_->writes_failed;
      r.failure = make_error("writing fake: No space left on device");
    }
    return r;
  }
  result<void> truncate(std::uint64_t size) override {
    if (size > d_->bytes.size()) return make_error("truncate past the end");
    d_->bytes.resize(size);
    return {};
  }
  result<void> sync() override { return {}; }
  result<void> close() override { return {}; }

 private:
  std::shared_ptr<fake_disk> d_;
};

// The recorder's rhythm: a flush after every `every` records (its tick), then close. `on_flush`
// sees each flush's result and may change the disk.
template <class F>
result<void> write_through(const std::vector<proto::message>& session, const std::shared_ptr<fake_disk>& disk,
                           std::uint16_t version, std::size_t every, F on_flush) {
  recording_file_writer w;
  if (auto ok = w.create(std::make_unique<fake_sink>(disk), {.version = version}); !ok) return ok;
  for (std::size_t i = 0; i < session.size(); ++i) {
    if (auto ok = w.append(session[i]); !ok) return ok;
    if ((i + 1) % every == 0) on_flush(w, w.flush());
  }
  return w.close();
}

// issue #18 item 14: a disk that fills during a recording and then frees. Every failed write is
// reported by the flush that met it (never a success while bytes are held), the file is at every
// moment a whole recording that is a prefix of the file an unlimited disk gets (cut back to its
// last whole block or record, nothing torn, nothing missing), and once the disk frees the held
// bytes are written: the same file, byte for byte. A disk that stays full leaves a whole prefix.
TEST(RealSession, ADiskThatFillsAndFreesLeavesTheSameFileAndAFullOneAWholePrefix) {
  const auto path = knotstream::test::bundled_recording();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "bundled recording missing: " << path;
  auto t = formats::load_recording(path);
  ASSERT_TRUE(t.ok()) << t.err().describe();
  codec::encoder_stats stats;
  const auto session = encode_session(*t, stats);
  constexpr std::size_t k_every = 1;  // 50 records: a flush after each

  for (const std::uint16_t version : {1, 2}) {
    SCOPED_TRACE("version " + std::to_string(version));
    auto whole = std::make_shared<fake_disk>();
    ASSERT_TRUE(write_through(session, whole, version, k_every, [](auto&, const result<void>& ok) {
                  EXPECT_TRUE(ok.ok());
                }).ok());
    const auto& reference = whole->bytes;
    const auto is_whole_prefix = [&](const std::vector<std::uint8_t>& b) {
      const auto c = proto::read_recording(b);
      return b.size() <= reference.size() && std::equal(b.begin(), b.end(), reference.begin()) && !c.failure &&
             c.discarded_bytes == 0;
    };

    // Fills at a third of the recording, frees after six failed flushes, fails two writes later.
    auto disk = std::make_shared<fake_disk>();
    disk->capacity = reference.size() / 3;
    std::size_t failed = 0, refused = 0, held_max = 0, checks = 0;
    bool freed = false;
    auto r = write_through(session, disk, version, k_every, [&](recording_file_writer& w, const result<void>& ok) {
      // Seen at once: a flush succeeds exactly when nothing is held.
      EXPECT_EQ(ok.ok(), w.held_bytes() == 0) << (ok ? "" : ok.err().describe());
      EXPECT_EQ(w.written_size(), disk->bytes.size());
      EXPECT_TRUE(is_whole_prefix(disk->bytes)) << disk->bytes.size() << " bytes on the disk";
      ++checks;
      if (!ok && freed) ++refused;
      if (!ok && !freed) {
        EXPECT_NE(ok.err().message.find("No space left on device"), std::string::npos) << ok.err().describe();
        held_max = std::max<std::size_t>(held_max, w.held_bytes());
        if (++failed == 6) {
          disk->capacity = std::numeric_limits<std::size_t>::max();
          disk->refuse = 2;
          freed = true;
        }
      }
    });
    ASSERT_TRUE(r.ok()) << r.err().describe();
    EXPECT_TRUE(freed);
    EXPECT_EQ(refused, 2u);
    EXPECT_EQ(disk->writes_failed, 8u);
    EXPECT_GT(held_max, 0u);
    EXPECT_TRUE(disk->bytes == reference) << disk->bytes.size() << " bytes, " << reference.size() << " expected";
    std::printf("version %u: %zu flushes checked, %zu failed on a full disk (up to %zu bytes held), "
                "then %zu refused; the file equals the one written without a fault (%zu bytes)\n",
                unsigned(version), checks, failed, held_max, refused, reference.size());

    // A disk that stays full: close fails, and the file is a whole prefix, cut on a record.
    auto full = std::make_shared<fake_disk>();
    full->capacity = reference.size() / 2;
    r = write_through(session, full, version, k_every, [](auto&, const result<void>&) {});
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(is_whole_prefix(full->bytes));
    EXPECT_GT(full->bytes.size(), reference.size() / 2 - 4200) << "more was cut than the last block";
    const auto c = proto::read_recording(full->bytes);
    EXPECT_GT(c.records.size(), session.size() / 3);
  }
}

}  // namespace
}  // namespace knotstream::client
