#pragma once
/// \file
/// Waiting on a condition instead of a clock: poll it with a short back-off until it holds, and
/// fail the test naming what was awaited when it never does. Header-only.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <string_view>
#include <thread>

namespace knotstream::test {

/// Polls `done()` until it returns true or `limit` has passed: the first poll at once, then after
/// 1 ms, doubling the pause up to `max_step` (a costly `done()`, one that connects or starts a
/// process, passes a longer one). Returns done()'s last value; at the deadline it is asked once
/// more.
template <class F>
bool eventually(F&& done, std::chrono::milliseconds limit,
                std::chrono::milliseconds max_step = std::chrono::milliseconds(50)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  std::chrono::milliseconds step(1);
  while (!done()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return done();
    std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(step, deadline - now));
    step = std::min(step * 2, max_step);
  }
  return true;
}

/// eventually() as an assertion: success, or a failure that says what was awaited and for how
/// long. Use as ASSERT_TRUE(wait_until(...)) (or EXPECT_TRUE; `<<` adds context).
template <class F>
[[nodiscard]] ::testing::AssertionResult wait_until(F&& done, std::chrono::milliseconds limit, std::string_view what,
                                                    std::chrono::milliseconds max_step = std::chrono::milliseconds(50)) {
  if (eventually(std::forward<F>(done), limit, max_step)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "timed out after " << limit.count() << " ms waiting for " << what;
}

}  // namespace knotstream::test
