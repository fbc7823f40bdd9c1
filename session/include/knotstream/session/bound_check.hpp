#pragma once
/// \file
/// bound_check: a decoded trajectory against its original, each channel in its own unit against
/// its own bound (a marker's in mm, a joint angle's in degrees, ...: the DESCRIPTOR's channel
/// table). What `knotstream compress` proves on every file it writes. Pure.

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::session {

/// The reconstruction error of one group of channels (one kind and unit).
struct channel_group_error {
  channel_kind kind = channel_kind::marker;
  std::string unit = "mm";
  double bound = 0;             ///< the largest bound of its channels, in `unit`
  std::size_t channels = 0;
  std::size_t samples = 0;      ///< valid original samples compared
  std::size_t violations = 0;   ///< samples over their channel's bound, or missing in the decode
  double max = 0;               ///< largest Euclidean error, in `unit`
  double rms = 0;
};

/// Every group, in order of first appearance, and the samples whose validity differs.
struct bound_report {
  std::vector<channel_group_error> groups;
  std::size_t validity_mismatches = 0;
  [[nodiscard]] std::size_t violations() const;
};

/// Each channel's bound and unit: the DESCRIPTOR's table, or every channel a marker within
/// `error_bound_mm` when the table is empty.
[[nodiscard]] std::vector<protocol::channel_info> channel_bounds(const protocol::descriptor& d);

/// Compare `decoded` to `original` sample by sample (Euclidean, in each channel's unit), each
/// channel against channels[c].error_bound (channels: one per original channel).
[[nodiscard]] bound_report check_bounds(const trajectory& original, const trajectory& decoded,
                                        std::span<const protocol::channel_info> channels);

}  // namespace knotstream::session
