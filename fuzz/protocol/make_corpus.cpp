// Writes the seed corpus of the protocol fuzzers (run by hand; the output is committed under
// fuzz/protocol/corpus/): valid streams and recordings of every record type, and a few broken
// variants. Usage: make_corpus <corpus dir>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/recording.hpp"
#include "../../tests/protocol/session_builder.hpp"

namespace {

void save(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace knotstream::protocol;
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

    std::vector<std::uint8_t> f;
    recording_writer w;
    w.begin(f);
    for (const auto& m : session) (void)w.append(m, f);
    (void)w.finish(f);
    save(dir / "recording" / ("session_" + std::to_string(seed)), f);
    auto cut = f;
    cut.resize(f.size() * 2 / 3);
    save(dir / "recording" / ("truncated_" + std::to_string(seed)), cut);
    auto bad = f;
    bad[f.size() / 2] ^= 0x10;
    save(dir / "recording" / ("corrupt_" + std::to_string(seed)), bad);
  }
  save(dir / "stream" / "oversize", {0, 0x4B, 0x4E, 0x53, 0x54, 1, 0, 0, 0, 0x11, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF});
  save(dir / "stream" / "bad_magic", {0, 'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P'});
  std::printf("corpus written to %s\n", dir.c_str());
  return 0;
}
