#pragma once

#include <type_traits>
#include <utility>
#include <variant>

#include "semmap/core/check.h"
#include "semmap/core/status.h"

namespace semmap {

/// A value or a non-ok Status (C++20 has no std::expected). Accessing the
/// value of an error Result is a programmer error and aborts.
template <typename T>
class [[nodiscard]] Result {
 public:
  static_assert(!std::is_same_v<T, Status>, "Result<Status> is meaningless");

  Result(T value) : data_(std::move(value)) {}        // NOLINT: implicit by design
  Result(Status status) : data_(std::move(status)) {  // NOLINT
    SEMMAP_CHECK(!std::get<Status>(data_).isOk())
        << "Result constructed from an OK status without a value";
  }

  bool isOk() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return isOk(); }

  /// OK when holding a value.
  Status status() const { return isOk() ? Status() : std::get<Status>(data_); }

  T& value() & {
    checkValue();
    return std::get<T>(data_);
  }
  const T& value() const& {
    checkValue();
    return std::get<T>(data_);
  }
  T&& value() && {
    checkValue();
    return std::get<T>(std::move(data_));
  }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  template <typename U>
  T valueOr(U&& fallback) const& {
    return isOk() ? std::get<T>(data_) : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  void checkValue() const {
    SEMMAP_CHECK(isOk()) << "Result has no value: " << std::get<Status>(data_).toString();
  }
  std::variant<T, Status> data_;
};

}  // namespace semmap

#define SEMMAP_CONCAT_INNER_(a, b) a##b
#define SEMMAP_CONCAT_(a, b) SEMMAP_CONCAT_INNER_(a, b)

/// `SEMMAP_ASSIGN_OR_RETURN(auto x, makeX());` declares/assigns x from the
/// Result's value or returns its status from the enclosing function.
#define SEMMAP_ASSIGN_OR_RETURN(lhs, expr) \
  SEMMAP_ASSIGN_OR_RETURN_IMPL_(SEMMAP_CONCAT_(semmap_result_, __LINE__), lhs, expr)
#define SEMMAP_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.isOk()) return tmp.status();               \
  lhs = std::move(tmp).value()
