#include "knotstream/protocol/channel_pattern.hpp"

namespace knotstream::protocol {

bool glob_match(std::string_view pattern, std::string_view text) noexcept {
  // Iterative matching with one backtrack point: linear in practice, no recursion on hostile input.
  std::size_t p = 0, t = 0, star = std::string_view::npos, mark = 0;
  while (t < text.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == text[t])) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

bool any_label_matches(const std::vector<std::string>& patterns, const std::vector<std::string>& labels) noexcept {
  for (const auto& p : patterns) {
    for (const auto& l : labels) {
      if (glob_match(p, l)) return true;
    }
  }
  return false;
}

}  // namespace knotstream::protocol
