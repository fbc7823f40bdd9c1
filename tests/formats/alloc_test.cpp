// The reader never allocates more than the input can justify. This binary replaces the global
// operator new to count the bytes requested while read_c3d runs (its own binary, so that the
// replacement touches no other test).
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "test_files.hpp"

namespace {
bool g_counting = false;
std::size_t g_bytes = 0;
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting) g_bytes += n;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
// GCC cannot see that operator new above is malloc, and warns on the matching free.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

std::size_t bytes_allocated_reading(const std::vector<std::uint8_t>& in) {
  g_bytes = 0;
  g_counting = true;
  { auto r = knotstream::formats::read_c3d(in); }
  g_counting = false;
  return g_bytes;
}

// A sample costs 25 bytes of output (vec3 + flag) for at least 8 bytes of input; parameters cost
// at most ~40 bytes per input byte (one std::string per 1-character label). 48x plus a constant
// for the fixed bookkeeping is the bound.
constexpr std::size_t k_factor = 48;
constexpr std::size_t k_constant = 64 * 1024;

TEST(C3dAllocation, BoundedByTheInputOnRealFiles) {
  KNOTSTREAM_REQUIRE_CORPUS();
  for (const auto& path : knotstream::test::corpus_files(".c3d")) {
    const auto in = knotstream::test::read_bytes(path);
    const std::size_t used = bytes_allocated_reading(in);
    EXPECT_LE(used, 4 * in.size() + k_constant) << path;  // real files: samples dominate
  }
}

TEST(C3dAllocation, BoundedByTheInputOnHostileCounts) {
  // A header that declares 65535 points x 65535 frames over a 1.5 KB input.
  std::vector<std::uint8_t> in(1536, 0);
  in[0] = 2;
  in[1] = 0x50;
  in[2] = 0xFF; in[3] = 0xFF;   // points
  in[6] = 1;                    // first frame
  in[8] = 0xFF; in[9] = 0xFF;   // last frame
  in[14] = 0x80; in[15] = 0xBF; // scale -1.0f
  in[16] = 3;                   // data start
  in[512] = 1; in[513] = 0x50; in[514] = 1; in[515] = 84;
  const std::uint8_t group[] = {5, 0xFF, 'P', 'O', 'I', 'N', 'T', 0, 0, 0};
  std::copy(std::begin(group), std::end(group), in.begin() + 516);
  const std::size_t used = bytes_allocated_reading(in);
  EXPECT_LE(used, k_factor * in.size() + k_constant);
  // And wide character parameters: 255 x 255 one-byte strings would need 65 KB of input.
  std::vector<std::uint8_t> big(512 * 200, 0);
  std::copy(in.begin(), in.begin() + 1536, big.begin());
  big[16] = 200;
  const std::size_t used_big = bytes_allocated_reading(big);
  EXPECT_LE(used_big, k_factor * big.size() + k_constant);
}

}  // namespace
