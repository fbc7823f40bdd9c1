#pragma once
/// \file
/// stall_watch: whether a client has stopped taking what it is sent (delivery.stall_timeout). The
/// server samples each connection: the bytes sent to the client that it has not acknowledged (the
/// socket's send queue, whether the kernel has sent them yet or not, plus anything the daemon
/// still holds for it) and the bytes it has acknowledged in all (TCP's cumulative ACK). A client is
/// stalled once bytes have been outstanding for the timeout without any acknowledgement progress:
/// what the daemon's socket buffer could still take does not count, only what reached the client.
/// The slack left is the client's own receive buffer: its kernel acknowledges what fits in it, read
/// or not, and Linux grows it as data arrives (docs/operations.md, "Delivery, resume and the spool"). Pure value type;
/// single-threaded; never throws.

#include <chrono>
#include <cstdint>
#include <optional>

namespace knotstream::daemon {

class stall_watch {
 public:
  using clock_type = std::chrono::steady_clock;

  /// What the connection looked like at `now`: `outstanding` bytes not acknowledged by the client,
  /// `acknowledged` bytes it has acknowledged since it connected (never decreasing).
  constexpr void sample(clock_type::time_point now, std::uint64_t outstanding, std::uint64_t acknowledged) noexcept {
    if (acknowledged != acknowledged_) {
      acknowledged_ = acknowledged;
      waiting_since_ = outstanding > 0 ? std::optional(now) : std::nullopt;
      return;
    }
    if (outstanding == 0) waiting_since_.reset();
    else if (!waiting_since_) waiting_since_ = now;
  }

  /// True when bytes have been outstanding, with no acknowledgement, for at least `timeout`.
  [[nodiscard]] constexpr bool stalled(clock_type::time_point now, clock_type::duration timeout) const noexcept {
    return waiting_since_ && now - *waiting_since_ >= timeout;
  }

  /// Since when bytes are outstanding without progress (nullopt: none are, or the client acked).
  [[nodiscard]] constexpr std::optional<clock_type::time_point> waiting_since() const noexcept { return waiting_since_; }

 private:
  std::uint64_t acknowledged_ = 0;
  std::optional<clock_type::time_point> waiting_since_;
};

}  // namespace knotstream::daemon
