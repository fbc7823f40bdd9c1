#pragma once
/// \file
/// Channel selection of SUBSCRIBE/RESUME: labels or globs (`*` any run, `?` one character).
/// Pure.

#include <string>
#include <string_view>
#include <vector>

namespace knotstream::daemon {

/// True when `text` matches `pattern` (`*` any run of characters, `?` exactly one).
bool glob_match(std::string_view pattern, std::string_view text) noexcept;
/// True when some label matches some pattern.
bool any_label_matches(const std::vector<std::string>& patterns, const std::vector<std::string>& labels) noexcept;

}  // namespace knotstream::daemon
