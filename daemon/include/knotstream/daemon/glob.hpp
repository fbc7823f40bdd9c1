#pragma once
/// \file
/// Channel selection of SUBSCRIBE/RESUME: the protocol's (knotstream/protocol/channel_pattern.hpp),
/// which clients use too.

#include "knotstream/protocol/channel_pattern.hpp"

namespace knotstream::daemon {

using protocol::any_label_matches;
using protocol::glob_match;

}  // namespace knotstream::daemon
