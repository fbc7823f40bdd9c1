#include "zstd_frame.hpp"

#include <new>

#include <zstd.h>

namespace knotstream::protocol::detail {

std::vector<std::uint8_t> zstd_compress(std::span<const std::uint8_t> plain, int level) {
  std::vector<std::uint8_t> out(ZSTD_compressBound(plain.size()));
  const std::size_t n = ZSTD_compress(out.data(), out.size(), plain.data(), plain.size(), level);
  // With a bound-sized buffer zstd fails only when it cannot allocate its context.
  if (ZSTD_isError(n)) throw std::bad_alloc();
  out.resize(n);
  return out;
}

result<std::vector<std::uint8_t>> zstd_decompress_exact(std::span<const std::uint8_t> frame, std::uint64_t size,
                                                        const std::string& what) {
  // The header's content size (unknown or an error reads as a huge value) must be the claim, and
  // the frame must fill the field: a second frame after it would add bytes nobody checked.
  if (ZSTD_getFrameContentSize(frame.data(), frame.size()) != size)
    return make_error(what + " is not one zstd frame of its stated size");
  if (ZSTD_findFrameCompressedSize(frame.data(), frame.size()) != frame.size())
    return make_error(what + " is not exactly one zstd frame");
  std::vector<std::uint8_t> plain(static_cast<std::size_t>(size));
  const std::size_t got = ZSTD_decompress(plain.data(), plain.size(), frame.data(), frame.size());
  if (ZSTD_isError(got) || got != plain.size()) return make_error(what + " does not decompress");
  return plain;
}

}  // namespace knotstream::protocol::detail
