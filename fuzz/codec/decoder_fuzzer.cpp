// Fuzz the stream decoder: the first byte picks a channel count (low 3 bits), the layout version
// (bits 3-4: 0 version 1, as the first seeds were written, 1 version 2, 2 and 3 version 3; capped at
// the current version) and the spline kind
// (bit 7 clear: the Hermite stream; set: the offline file formats, bit 6 choosing sync), the rest
// is split into records (2-byte little-endian length + bytes); odd records are sync points, even
// ones batches (offline payloads). Every decoded sample is then evaluated, so malformed knots must
// never crash or hang.
#include <cstddef>
#include <cstdint>
#include <span>

#include "knotstream/codec/knot_decoder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  knotstream::codec::codec_descriptor d;
  d.error_bound_mm = 1;
  d.position_step_mm = 1.1;
  d.tangent_divisor = 3;
  d.rate_hz = 100;
  d.channel_count = 1u + data[0] % 8u;
  const unsigned v = 1u + ((data[0] >> 3) & 3u);
  d.version = std::uint8_t(v < knotstream::codec::k_codec_version ? v : knotstream::codec::k_codec_version);
  d.max_latency_frames = 10;
  d.batch_frames = 10;
  if (data[0] & 0x80u) {
    d.kind = (data[0] & 0x40u) ? knotstream::codec::spline_kind::natural_cubic_sync
                               : knotstream::codec::spline_kind::natural_cubic_offline;
    d.tangent_divisor = 1;
    d.max_latency_frames = 0;
    d.batch_frames = 1;
  }
  auto dec = knotstream::codec::knot_decoder::create(d);
  if (!dec) return 0;
  std::span<const std::uint8_t> in(data + 1, size - 1);
  for (unsigned rec = 0; in.size() >= 2; ++rec) {
    const std::size_t n = std::size_t(in[0]) | (std::size_t(in[1]) << 8);
    in = in.subspan(2);
    const auto body = in.first(n < in.size() ? n : in.size());
    in = in.subspan(body.size());
    if (rec % 2 == 1) {
      (void)dec->apply_sync(body);
    } else {
      (void)dec->decode_batch(body);
    }
  }
  const std::int64_t last = dec->decoded_through();
  for (std::uint32_t c = 0; c < d.channel_count; ++c)
    for (std::int64_t f = 0; f <= last && f < 4096; ++f) (void)dec->sample(c, f);
  return 0;
}
