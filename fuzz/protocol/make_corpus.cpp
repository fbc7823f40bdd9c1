// Writes the seed corpus of the protocol fuzzers (run by hand; the output is committed under
// fuzz/protocol/corpus/): valid streams and recordings of every record type in version 1 and
// version 2 (docs/protocol.md §9: wire records after a version 2 WELCOME, with bare SYNCs;
// recordings of blocks, with carried GAPs and seek points), a session with a channel table and
// analog records, and broken variants of each.
// Usage: make_corpus <corpus dir>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/step_state.hpp"
#include "../../tests/protocol/session_builder.hpp"

namespace {

void save(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

using namespace knotstream::protocol;

std::vector<std::uint8_t> recording(const std::vector<message>& session, const recording_options& o) {
  std::vector<std::uint8_t> f;
  recording_writer w(o);
  w.begin(f);
  for (const auto& m : session) (void)w.append(m, f);
  (void)w.finish(f);
  return f;
}

// The version 2 wire records of a session as a server sends them to a client in step from the
// start: a SYNC bare but after a SKIP.
void append_wire_v2(const std::vector<message>& session, std::vector<std::uint8_t>& out) {
  step_state step;
  for (const auto& m : session) {
    bool bare = false;
    if (std::holds_alternative<descriptor>(m)) step.on_descriptor(true);
    if (std::holds_alternative<skip>(m)) step.on_skip();
    if (std::holds_alternative<sync>(m)) {
      bare = step.sync_may_be_bare(false);
      step.on_sync(!bare);
    }
    (void)encode_compact_record(m, out, 0, bare);
  }
}

// Offsets of the blocks of a version 2 file, from the first after the header.
std::vector<std::size_t> block_starts(const std::vector<std::uint8_t>& f) {
  std::vector<std::size_t> starts;
  std::size_t at = k_file_header_size;
  while (at < f.size()) {
    starts.push_back(at);
    std::uint64_t len = 0;
    int shift = 0;
    while (f[at] & 0x80) len |= std::uint64_t(f[at++] & 0x7F) << (shift += 7, shift - 7);
    len |= std::uint64_t(f[at++]) << shift;
    at += len + 4;
  }
  return starts;
}

// A session small enough to read: GAPs right after their KNOTS (carried in a version 2 file),
// SYNCs that go bare, a SKIP and the SYNC with a state after it, a new epoch.
std::vector<message> small_session() {
  const session_id sid{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  descriptor d;
  d.seq = 10;
  d.session = sid;
  d.epoch = 1;
  d.rate_hz = 100;
  d.first_frame = 500;
  d.error_bound_mm = 5;
  d.device_model = "dev";
  d.labels = {"LASI", "RASI", "LKNE"};
  d.codec_descriptor = {1, 2, 3, 4};
  descriptor d2 = d;
  d2.seq = 24;
  d2.epoch = 2;
  return {
      d,
      sync{11, 1, 500, {9, 9, 9}},
      knots{12, 1, 500, 510, {1, 2, 3, 4, 5, 6}},
      gap{13, 1, 0, 505, 510},
      gap{14, 1, 2, 500, 512},
      knots{15, 1, 510, 520, {7, 8, 9}},
      sync{16, 1, 520, {4, 4}},
      knots{17, 1, 520, 530, {1}},
      skip{18, 20, skip_reason::live_policy},
      sync{20, 1, 540, {5, 5, 5}},
      knots{21, 1, 540, 550, {2, 2}},
      gap{22, 1, 1, 545, 551},
      sync{23, 1, 550, {6}},
      d2,
      sync{25, 2, 550, {7, 7}},
      knots{26, 2, 550, 560, {3}},
      end{27, end_reason::source_ended, 60, 0, 5, 13},
  };
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir / "stream");
  std::filesystem::create_directories(dir / "recording");

  std::vector<message> control{
      challenge{1, 1, {}, {}, true, "knotstreamd"},
      hello{1, 1, k_cap_all, role::recorder, "rec", {}, bytes(32, 7)},
      welcome{1, k_cap_all, {}, 1, 5, 6, bytes(32, 9)},
      subscribe{delivery::live, {"L*", "RASI"}},
      resume{{}, 41, delivery::record, {}},
      ping{1, 2}, pong{1, 2, 3, 4}, heartbeat{3, false}, error_record{3, "bad proof"},
      stats_request{}, sync_request{}, stats{{{"frames_in", 10}, {"clients", 2}}},
      unknown_record{0x4000, {1, 2, 3}},
  };
  int n = 0;
  for (const auto& m : control) {
    std::vector<std::uint8_t> s{0};  // mode 0: preamble, session rules, 16 MiB
    encode_preamble(s);
    (void)encode(m, s);
    save(dir / "stream" / ("control_" + std::to_string(n++)), s);
  }
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const auto session = knotstream::protocol::test::make_session(seed, 20 * seed, std::uint16_t(seed * 2));
    std::vector<std::uint8_t> s{std::uint8_t(seed * 8)};  // also vary the split point
    encode_preamble(s);
    for (const auto& m : session) (void)encode(m, s);
    save(dir / "stream" / ("session_" + std::to_string(seed)), s);

    const auto f = recording(session, recording_options{.version = 1});
    save(dir / "recording" / ("session_" + std::to_string(seed)), f);
    auto cut = f;
    cut.resize(f.size() * 2 / 3);
    save(dir / "recording" / ("truncated_" + std::to_string(seed)), cut);
    auto bad = f;
    bad[f.size() / 2] ^= 0x10;
    save(dir / "recording" / ("corrupt_" + std::to_string(seed)), bad);
  }

  // Version 2 (§9). Recordings: whole, cut, a block with a bad CRC, and a block whose length is
  // damaged (smaller: its CRC fails; larger, running past the end: damage, not a cut, §9.5).
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const auto session = seed == 1 ? small_session() : knotstream::protocol::test::make_session(seed, 40 * seed, 3);
    const auto f = recording(session, recording_options{.version = 2, .seek_interval_s = 0.05, .block_bytes = 200});
    const std::string n = std::to_string(seed);
    save(dir / "recording" / ("v2_session_" + n), f);
    auto cut = f;
    cut.resize(f.size() * 2 / 3);
    save(dir / "recording" / ("v2_truncated_" + n), cut);
    auto bad = f;
    bad[f.size() / 2] ^= 0x10;
    save(dir / "recording" / ("v2_corrupt_" + n), bad);
    const auto blocks = block_starts(f);
    if (blocks.size() >= 3) {
      auto shorter = f;
      shorter[blocks[1]] ^= 0x01;
      save(dir / "recording" / ("v2_length_smaller_" + n), shorter);
      // The length of a block before the last made larger than the bytes left to the end of
      // the file, in place: the last byte of its varint raised to 0x7F.
      for (std::size_t b = 1; b + 1 < blocks.size(); ++b) {
        std::size_t last = blocks[b];
        while (f[last] & 0x80) ++last;
        const std::uint64_t raised = last == blocks[b] ? 0x7F : (std::uint64_t(f[blocks[b]] & 0x7F) | 0x7F << 7);
        if (last > blocks[b] + 1 || raised + (last - blocks[b]) + 5 <= f.size() - blocks[b]) continue;
        auto longer = f;
        longer[last] = 0x7F;
        save(dir / "recording" / ("v2_length_past_end_" + n), longer);
        break;
      }
    }
  }
  // Wire: the handshake in version 1, a WELCOME of version 2, then version 2 records (bare SYNCs
  // while in step; with a state after a SKIP) and a client's SYNC_REQUEST and PING.
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const auto session = seed == 1 ? small_session() : knotstream::protocol::test::make_session(seed, 30 * seed, 2);
    std::vector<std::uint8_t> s{std::uint8_t(seed * 8)};  // preamble, session rules; split at seed × 8 bytes
    encode_preamble(s);
    (void)encode(challenge{1, 2, {}, {}, true, "knotstreamd"}, s);
    (void)encode(welcome{2, k_cap_all, {}, 1, 5, 6, bytes(32, 9)}, s);
    append_wire_v2(session, s);
    (void)encode_compact_record(sync_request{}, s);
    (void)encode_compact_record(ping{7, 8}, s);
    const std::string n = std::to_string(seed);
    save(dir / "stream" / ("v2_welcome_session_" + n), s);
    auto bad = s;
    bad[s.size() * 3 / 4] ^= 0x04;
    save(dir / "stream" / ("v2_welcome_corrupt_" + n), bad);
  }
  // Version 2 records from the start (the mode byte's cut field at 31, §9.7), split at its middle.
  {
    std::vector<std::uint8_t> s{std::uint8_t(31 << 3 | 1)};
    append_wire_v2(small_session(), s);
    save(dir / "stream" / "v2_records_small", s);
  }
  // A DESCRIPTOR with a channel table, PARAMETERS, ANALOG_SETUP and ANALOG in every coding
  // (§4.12.1, §4.21-4.23): a version 1 stream, version 2 wire records, both recording versions.
  {
    const auto session = knotstream::protocol::test::analog_session();
    std::vector<std::uint8_t> s{24};
    encode_preamble(s);
    for (const auto& m : session) (void)encode(m, s);
    save(dir / "stream" / "analog_session", s);
    std::vector<std::uint8_t> w{24};
    encode_preamble(w);
    (void)encode(welcome{2, k_cap_all, {}, 1, 5, 6, bytes(32, 9)}, w);
    append_wire_v2(session, w);
    save(dir / "stream" / "v2_welcome_analog_session", w);
    save(dir / "recording" / "analog_session", recording(session, recording_options{.version = 1}));
    save(dir / "recording" / "v2_analog_session", recording(session, recording_options{.version = 2}));
  }
  save(dir / "stream" / "oversize", {0, 0x4B, 0x4E, 0x53, 0x54, 1, 0, 0, 0, 0x11, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF});
  save(dir / "stream" / "bad_magic", {0, 'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P'});
  std::printf("corpus written to %s\n", dir.c_str());
  return 0;
}
