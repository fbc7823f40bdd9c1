#pragma once
/// \file
/// session_validator: the cross-record rules of spec §6 (sequence numbers, descriptor epochs).

#include <cstdint>
#include <optional>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol {

/// Checks a sequence of decoded records against spec §6: strictly increasing, contiguous
/// sequence numbers unless a SKIP announces the hole; epochs; nothing epoch-bound before a
/// DESCRIPTOR; GAP channel within the channel count; KNOTS frame ranges not going back; at most
/// one PARAMETERS and one ANALOG_SETUP an epoch, ANALOG after the ANALOG_SETUP, its frames from
/// the DESCRIPTOR's first frame on, in order without overlap, its value count the setup's.
///
/// Plain value type (copy it to carry the state across a reconnection); not synchronised.
class session_validator {
 public:
  /// Check `m` and, when valid, account for it. On error the state is unchanged.
  result<void> check(const message& m);

  /// The last accepted session record's seq, if any.
  [[nodiscard]] std::optional<std::uint64_t> last_seq() const { return last_seq_; }
  /// The seq the next session record must have, when the records so far say (the last seq + 1,
  /// or the end of the SKIPs since).
  [[nodiscard]] std::optional<std::uint64_t> next_seq() const {
    if (pending_skip_end_) return pending_skip_end_;
    if (last_seq_) return *last_seq_ + 1;
    return std::nullopt;
  }
  /// The current session (from the last DESCRIPTOR), if any.
  [[nodiscard]] const std::optional<session_id>& session() const { return session_; }
  /// The current descriptor epoch, if a DESCRIPTOR was seen.
  [[nodiscard]] std::optional<std::uint32_t> epoch() const { return epoch_; }
  /// The current channel count, if a DESCRIPTOR was seen.
  [[nodiscard]] std::optional<std::uint16_t> channel_count() const { return channels_; }

 private:
  std::optional<session_id> session_;
  std::optional<std::uint32_t> epoch_;
  std::optional<std::uint16_t> channels_;
  std::optional<std::uint64_t> last_seq_;
  std::optional<std::uint64_t> pending_skip_end_;  ///< a SKIP starting at last_seq_+1 ends here
  std::optional<std::uint64_t> knots_frame_end_;   ///< within the current epoch
  bool ended_ = false;                             ///< END seen for the current session
  std::uint64_t first_frame_ = 0;                  ///< the last DESCRIPTOR's first frame
  // Within the current epoch:
  bool parameters_seen_ = false;
  struct analog_layout {
    std::uint16_t channels = 0;
    std::uint32_t samples_per_frame = 0;
  };
  std::optional<analog_layout> analog_setup_;
  std::optional<std::uint64_t> analog_frame_end_;
};

}  // namespace knotstream::protocol
