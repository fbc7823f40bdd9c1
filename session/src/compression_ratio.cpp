#include "knotstream/session/compression_ratio.hpp"

#include <cstdio>

namespace knotstream::session {
namespace {

std::string one_decimal(std::uint64_t denominator, double ratio) {
  if (denominator == 0) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.1fx", ratio);
  return buf;
}

}  // namespace

std::string describe(const compression_ratio& r) {
  return one_decimal(r.bytes, r.stored()) + " (payload " + one_decimal(r.payload_bytes, r.payload()) + ")";
}

}  // namespace knotstream::session
