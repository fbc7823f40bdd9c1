#pragma once
// decompress_stream (segment walk from a basis table) against knot_decoder::sample (a search per
// sample) over every frame and channel: the tests require them to agree bit for bit.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstring>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/knot_decoder.hpp"

namespace knotstream::test {

struct sample_agreement {
  std::size_t present = 0;   ///< samples both give
  std::size_t validity = 0;  ///< samples one gives and the other does not
  std::size_t differ = 0;    ///< present samples whose bits differ
};

/// Decodes `s` both ways (`frames` frames) and counts agreement; a decoding error fails the test.
inline sample_agreement compare_decompress_with_sample(const codec::encoded_stream& s, std::size_t frames) {
  sample_agreement r;
  auto d = codec::decompress_stream(s, frames, {});
  auto dec = codec::knot_decoder::create(s.descriptor);
  if (!d.ok() || !dec.ok()) {
    ADD_FAILURE() << "decoder could not be created or decompress_stream failed";
    return r;
  }
  for (const auto& rec : s.records) {
    if (rec.type != codec::stream_record::kind::batch) continue;
    if (auto k = dec->decode_batch(rec.bytes); !k.ok()) {
      ADD_FAILURE() << k.err().describe();
      return r;
    }
  }
  for (std::size_t f = 0; f < frames; ++f)
    for (std::size_t m = 0; m < d->marker_count(); ++m) {
      const auto want = dec->sample(m, std::int64_t(f));
      const std::size_t i = d->index(f, m);
      if ((d->valid[i] != 0) != want.has_value()) ++r.validity;
      if (!want || !d->valid[i]) continue;
      ++r.present;
      if (std::memcmp(&d->positions_mm[i], &*want, sizeof(vec3)) != 0) ++r.differ;
    }
  return r;
}

}  // namespace knotstream::test
