#pragma once
/// \file
/// Channel selection of SUBSCRIBE/RESUME (docs/protocol.md §4.4): labels or globs (`*` any run,
/// `?` one character). The server checks a subscription with it; a client shows only the
/// channels it asked for (selection is a hint: a server may deliver every channel). Pure.

#include <string>
#include <string_view>
#include <vector>

namespace knotstream::protocol {

/// True when `text` matches `pattern` (`*` any run of characters, `?` exactly one).
bool glob_match(std::string_view pattern, std::string_view text) noexcept;
/// True when some label matches some pattern.
bool any_label_matches(const std::vector<std::string>& patterns, const std::vector<std::string>& labels) noexcept;

}  // namespace knotstream::protocol
