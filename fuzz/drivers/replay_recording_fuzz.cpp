// libFuzzer target: a knotstream recording (.ksr) as the replay source decodes it — the file
// reader, the session rules and the codec's decoder over untrusted bytes. A decoded trajectory
// must be well formed: one flag per sample, finite positions wherever a sample is valid.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <span>

#include "knotstream/drivers/replay_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  (void)knotstream::drivers::sniff_recording(bytes);
  // The daemon's form: a file cut short keeps its complete prefix (and says where it was cut).
  std::optional<knotstream::drivers::recording_cut> cut;
  auto t = knotstream::drivers::decode_knotstream_recording(bytes, &cut);
  if (t && cut && cut->frames != t->frames) std::abort();
  if (!t) {
    if (t.err().message.empty()) std::abort();
    return 0;
  }
  if (t->frames == 0 || t->marker_count() == 0 || !(t->rate_hz > 0)) std::abort();
  if (t->valid.size() != t->frames * t->marker_count() || t->positions_mm.size() != t->valid.size()) std::abort();
  for (std::size_t i = 0; i < t->valid.size(); ++i) {
    if (t->valid[i] > 1) std::abort();
    if (t->valid[i] && !t->positions_mm[i].finite()) std::abort();
  }
  return 0;
}
