#pragma once
/// \file
/// backoff: reconnection delays, doubling from an initial delay up to a ceiling.

#include <algorithm>
#include <chrono>

namespace knotstream::client {

/// Exponential backoff without jitter. Plain value type; not synchronised.
class backoff {
 public:
  backoff(std::chrono::milliseconds initial, std::chrono::milliseconds ceiling)
      : initial_(initial), ceiling_(std::max(initial, ceiling)), next_(initial) {}
  /// The delay before the next attempt; doubles the one after, up to the ceiling.
  std::chrono::milliseconds next() {
    const auto d = next_;
    next_ = std::min(ceiling_, next_ * 2);
    return d;
  }
  /// After a successful connection: start again from the initial delay.
  void reset() { next_ = initial_; }

 private:
  std::chrono::milliseconds initial_, ceiling_, next_;
};

}  // namespace knotstream::client
