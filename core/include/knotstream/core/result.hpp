#pragma once
/// \file
/// result<T>: the return type of every fallible call in the pure libraries.
///
/// A pure library never throws on bad data and never logs; it returns a value or an error that
/// says what is wrong and where (a byte offset into the input, when there is one).

#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <variant>

namespace knotstream {

/// What went wrong, for a human: a message, and where in the input (byte offset) when known.
struct error {
  static constexpr std::uint64_t k_no_offset = std::numeric_limits<std::uint64_t>::max();

  std::string message;
  std::uint64_t offset = k_no_offset;

  /// "message (at byte N)" or just the message when there is no offset.
  [[nodiscard]] std::string describe() const {
    if (offset == k_no_offset) return message;
    return message + " (at byte " + std::to_string(offset) + ")";
  }
};

/// Make an error, optionally at a byte offset.
inline error make_error(std::string message, std::uint64_t offset = error::k_no_offset) {
  return error{std::move(message), offset};
}

/// Either a T or an error. Not thread-safe beyond what T is; never throws by itself except when
/// value() is called on an error (a bug: assert-like, throws std::bad_variant_access).
template <class T>
class [[nodiscard]] result {
 public:
  result(T value) : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT(implicit)
  result(error e) : v_(std::in_place_index<1>, std::move(e)) {}      // NOLINT(implicit)

  [[nodiscard]] bool ok() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &std::get<0>(v_); }
  const T* operator->() const { return &std::get<0>(v_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  [[nodiscard]] const error& err() const { return std::get<1>(v_); }

 private:
  std::variant<T, error> v_;
};

/// result<void>: success or an error.
template <>
class [[nodiscard]] result<void> {
 public:
  result() = default;
  result(error e) : e_(std::move(e)), ok_(false) {}  // NOLINT(implicit)
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  [[nodiscard]] const error& err() const { return e_; }

 private:
  error e_;
  bool ok_ = true;
};

}  // namespace knotstream
