// Fuzz target: read_trc on arbitrary text never crashes; what it reads, write_trc writes and
// read_trc reads back identically (shortest round-trip decimals).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "knotstream/formats/trc.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace knotstream::formats;
  auto r = read_trc(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!r.ok()) {
    check(!r.err().message.empty());
    return 0;
  }
  const auto& t = r->points;
  check(t.positions_mm.size() == t.frames * t.marker_count());
  check(t.valid.size() == t.positions_mm.size());
  auto text = write_trc(t);
  if (!text.ok()) return 0;
  auto back = read_trc(*text);
  check(back.ok());
  check(back->points.frames == t.frames && back->points.labels == t.labels);
  check(back->points.valid == t.valid);
  for (std::size_t i = 0; i < t.valid.size(); ++i) {
    if (!t.valid[i]) continue;
    const auto a = t.positions_mm[i], b = back->points.positions_mm[i];
    // Unknown units keep values as they are, so the round trip must be exact in every case
    // but a unit conversion, which the writer avoids by writing millimetres.
    check(a == b);
  }
  return 0;
}
