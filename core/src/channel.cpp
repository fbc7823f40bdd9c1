#include "knotstream/core/channel.hpp"

namespace knotstream {

std::string_view to_string(channel_kind k) noexcept {
  switch (k) {
    case channel_kind::marker: return "marker";
    case channel_kind::angle: return "angle";
    case channel_kind::force: return "force";
    case channel_kind::moment: return "moment";
    case channel_kind::power: return "power";
    case channel_kind::scalar: return "scalar";
  }
  return "unknown";
}

std::optional<channel_kind> parse_channel_kind(std::string_view name) noexcept {
  for (const channel_kind k : k_channel_kinds) {
    if (to_string(k) == name) return k;
  }
  return std::nullopt;
}

}  // namespace knotstream
