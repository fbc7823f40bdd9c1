// codec_descriptor serialisation: fixed 64-byte little-endian record.
#include <bit>
#include <cmath>
#include <cstring>

#include "knotstream/codec/descriptor.hpp"

namespace knotstream::codec {
namespace {

constexpr std::uint8_t k_magic[4] = {'K', 'S', 'C', 'D'};

void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
}
void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
}
void put_f64(std::vector<std::uint8_t>& out, double v) { put_u64(out, std::bit_cast<std::uint64_t>(v)); }
std::uint64_t get_u(std::span<const std::uint8_t> b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= std::uint64_t(b[at + std::size_t(i)]) << (8 * i);
  return v;
}

}  // namespace

result<void> validate(const codec_descriptor& d) {
  if (!is_supported_version(d.version)) return make_error("unsupported codec version " + std::to_string(d.version));
  if (d.kind != spline_kind::hermite_stream && !is_natural(d.kind)) return make_error("unknown spline kind");
  if (is_natural(d.kind) && (d.tangent_divisor != 1 || d.max_latency_frames != 0 || d.batch_frames != 1))
    return make_error("offline kinds have tangent divisor 1, latency 0 and batch length 1");
  if (!(std::isfinite(d.error_bound_mm) && d.error_bound_mm >= 1e-6 && d.error_bound_mm <= 1e6))
    return make_error("error bound must be within [1e-6, 1e6] mm");
  if (!(std::isfinite(d.position_step_mm) && d.position_step_mm > 0 &&
        d.position_step_mm <= 2.0 * d.error_bound_mm))
    return make_error("position step must be positive and at most twice the error bound");
  if (d.tangent_divisor < 1 || d.tangent_divisor > 65536) return make_error("tangent divisor out of range");
  if (!(std::isfinite(d.rate_hz) && d.rate_hz >= 0 && d.rate_hz <= 1e6)) return make_error("rate out of range");
  if (d.channel_count > k_max_channels) return make_error("channel count out of range");
  if (d.batch_frames < 1 || d.batch_frames > 65535) return make_error("batch length out of range");
  if (d.max_latency_frames > 65535) return make_error("latency out of range");
  return {};
}

std::vector<std::uint8_t> serialize(const codec_descriptor& d) {
  std::vector<std::uint8_t> out;
  out.reserve(k_descriptor_size);
  out.insert(out.end(), std::begin(k_magic), std::end(k_magic));
  out.push_back(d.version);
  out.push_back(std::uint8_t(d.kind));
  out.push_back(0);
  out.push_back(0);
  put_f64(out, d.error_bound_mm);
  put_f64(out, d.position_step_mm);
  put_f64(out, d.rate_hz);
  put_u32(out, d.tangent_divisor);
  put_u32(out, d.channel_count);
  put_u32(out, d.max_latency_frames);
  put_u32(out, d.batch_frames);
  put_u64(out, std::uint64_t(d.first_frame_number));
  out.resize(k_descriptor_size, 0);
  return out;
}

result<codec_descriptor> parse_descriptor(std::span<const std::uint8_t> b) {
  if (b.size() != k_descriptor_size)
    return make_error("descriptor must be " + std::to_string(k_descriptor_size) + " bytes", 0);
  if (std::memcmp(b.data(), k_magic, 4) != 0) return make_error("not a knotstream codec descriptor", 0);
  codec_descriptor d;
  d.version = b[4];
  if (!is_supported_version(d.version)) return make_error("unsupported codec version", 4);
  d.kind = spline_kind(b[5]);
  if (d.kind != spline_kind::hermite_stream && !is_natural(d.kind)) return make_error("unknown spline kind", 5);
  if (b[6] != 0 || b[7] != 0) return make_error("reserved bytes must be zero", 6);
  d.error_bound_mm = std::bit_cast<double>(get_u(b, 8, 8));
  d.position_step_mm = std::bit_cast<double>(get_u(b, 16, 8));
  d.rate_hz = std::bit_cast<double>(get_u(b, 24, 8));
  d.tangent_divisor = std::uint32_t(get_u(b, 32, 4));
  d.channel_count = std::uint32_t(get_u(b, 36, 4));
  d.max_latency_frames = std::uint32_t(get_u(b, 40, 4));
  d.batch_frames = std::uint32_t(get_u(b, 44, 4));
  d.first_frame_number = std::int64_t(get_u(b, 48, 8));
  for (std::size_t i = 56; i < k_descriptor_size; ++i)
    if (b[i] != 0) return make_error("reserved bytes must be zero", i);
  if (auto v = validate(d); !v) return make_error(v.err().message, 8);
  return d;
}

}  // namespace knotstream::codec
