#include "knotstream/packets/link_budget.hpp"

#include <cstdio>
#include <limits>

namespace knotstream::packets {

link_need link_budget(std::uint32_t baud, std::size_t markers, encoding e, double rate_hz) {
  link_need n;
  n.bytes_per_frame = static_cast<double>(frame_packet_size(markers, e));
  n.needed_bytes_per_s = n.bytes_per_frame * rate_hz;
  n.needed_baud = n.needed_bytes_per_s * 10.0;
  if (baud == 0) {
    n.usable_bytes_per_s = std::numeric_limits<double>::infinity();
    n.fits = true;
    return n;
  }
  n.usable_bytes_per_s = k_serial_usable_share * static_cast<double>(baud) / 10.0;
  n.fits = n.needed_bytes_per_s <= n.usable_bytes_per_s;
  return n;
}

result<void> check_link(std::uint32_t baud, std::size_t markers, encoding e, double rate_hz) {
  const link_need n = link_budget(baud, markers, e, rate_hz);
  if (n.fits) return {};
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%g Hz x %zu markers (%s, %.0f bytes/frame) needs %.0f baud, but the %u baud link "
                "carries at most %zu markers at that rate: lower the rate, use fewer markers or "
                "the int24 encoding, a faster baud rate, or USB",
                rate_hz, markers, encoding_name(e), n.bytes_per_frame, n.needed_baud, baud,
                max_markers(baud, e, rate_hz));
  return make_error(buf);
}

std::size_t max_markers(std::uint32_t baud, encoding e, double rate_hz) {
  if (baud == 0 || rate_hz <= 0) return k_max_markers;
  const double per_frame = k_serial_usable_share * static_cast<double>(baud) / 10.0 / rate_hz;
  const double fixed = static_cast<double>(k_overhead + k_frame_header_size);
  if (per_frame < fixed) return 0;
  const auto n = static_cast<std::size_t>((per_frame - fixed) / static_cast<double>(marker_bytes(e)));
  return n < k_max_markers ? n : k_max_markers;
}

const char* encoding_name(encoding e) {
  switch (e) {
    case encoding::int32_centi_mm: return "int32";
    case encoding::float32_mm: return "float32";
    case encoding::int24_centi_mm: return "int24";
  }
  return "unknown";
}

}  // namespace knotstream::packets
