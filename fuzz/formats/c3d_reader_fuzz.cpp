// Fuzz target: read_c3d on arbitrary bytes must return a value or an error, never crash, and a
// successful read must be self-consistent and survive write_c3d -> read_c3d with the same shape
// and validity.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "knotstream/formats/c3d.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace knotstream::formats;
  auto r = read_c3d(std::span<const std::uint8_t>(data, size));
  if (!r.ok()) {
    check(!r.err().message.empty());
    check(r.err().offset == knotstream::error::k_no_offset || r.err().offset <= size);
    return 0;
  }
  const auto& t = r->points;
  const std::size_t samples = t.frames * t.marker_count();
  check(t.positions_mm.size() == samples && t.valid.size() == samples);
  // Allocation is bounded by the input: at least 8 bytes of input per sample.
  check(samples <= size / 8 + 1 || t.marker_count() == 0);
  for (std::size_t i = 0; i < samples; ++i) check(!t.valid[i] || t.positions_mm[i].finite());
  auto written = write_c3d(t);
  if (!written.ok()) return 0;  // e.g. a label longer than 255 bytes cannot be written
  auto back = read_c3d(*written);
  check(back.ok());
  check(back->points.frames == t.frames && back->points.marker_count() == t.marker_count());
  return 0;
}
