// Fuzz target: read_csv on arbitrary text never crashes; what it reads, write_csv writes and
// read_csv reads back identically (labels, frames, validity, values bit for bit: shortest
// round-trip decimals), with a rate exactly when the first read had one.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "knotstream/formats/csv.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace knotstream::formats;
  auto r = read_csv(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!r.ok()) {
    check(!r.err().message.empty());
    check(r.err().offset == knotstream::error::k_no_offset || r.err().offset <= size);
    return 0;
  }
  const auto& t = *r;
  check(t.positions_mm.size() == t.frames * t.marker_count());
  check(t.valid.size() == t.positions_mm.size());
  check(t.rate_hz == 0 || (t.rate_hz > 0 && t.rate_hz < 1e308 * 1.7));
  for (std::size_t i = 0; i < t.valid.size(); ++i) check(!t.valid[i] || t.positions_mm[i].finite());
  auto back = read_csv(write_csv(t));
  check(back.ok());
  check(back->frames == t.frames && back->labels == t.labels && back->valid == t.valid);
  check(back->frames == 0 || back->first_frame == t.first_frame);
  check((back->rate_hz > 0) == (t.rate_hz > 0 && t.frames >= 2));
  for (std::size_t i = 0; i < t.valid.size(); ++i) {
    if (t.valid[i]) check(back->positions_mm[i] == t.positions_mm[i]);
  }
  return 0;
}
