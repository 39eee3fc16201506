// Errors as values: a Status with a code, a message and the input field it concerns, and
// Expected<T> = a value or a Status. Core never throws for bad input; asserts are for
// programmer mistakes only.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace pdeface {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,   // a value the caller supplied is wrong (maps to HTTP 400)
  kNotFound,          // a named thing (model, AU, expression) does not exist (HTTP 404)
  kOutOfRange,        // a number outside its documented range or cap (HTTP 400)
  kDataLoss,          // a file or buffer is truncated or corrupt
  kIoError,           // the operating system refused a read or write
  kInternal,          // a bug or an encoder failure (HTTP 500)
};

const char* status_code_name(StatusCode code);

class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message, std::string field = {})
      : code_(code), message_(std::move(message)), field_(std::move(field)) {}

  static Status ok() { return Status(); }
  bool is_ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // The request field, CLI option or file the error concerns ("aus.AU12"); may be empty.
  const std::string& field() const { return field_; }
  // "field: message" (or just the message when no field is set).
  std::string to_string() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
  std::string field_;
};

inline Status invalid_argument(std::string message, std::string field = {}) {
  return Status(StatusCode::kInvalidArgument, std::move(message), std::move(field));
}
inline Status not_found(std::string message, std::string field = {}) {
  return Status(StatusCode::kNotFound, std::move(message), std::move(field));
}
inline Status out_of_range(std::string message, std::string field = {}) {
  return Status(StatusCode::kOutOfRange, std::move(message), std::move(field));
}
inline Status data_loss(std::string message, std::string field = {}) {
  return Status(StatusCode::kDataLoss, std::move(message), std::move(field));
}
inline Status io_error(std::string message, std::string field = {}) {
  return Status(StatusCode::kIoError, std::move(message), std::move(field));
}
inline Status internal_error(std::string message, std::string field = {}) {
  return Status(StatusCode::kInternal, std::move(message), std::move(field));
}

// A value of T or the Status that explains why there is none.
template <typename T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  Expected(Status status) : v_(std::move(status)) {  // NOLINT: implicit by design
    assert(!std::get<Status>(v_).is_ok() && "Expected built from an ok Status");
  }
  bool has_value() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return has_value(); }
  const T& value() const& { return std::get<T>(v_); }
  T& value() & { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  // The error; Status::ok() when a value is held.
  Status status() const { return has_value() ? Status() : std::get<Status>(v_); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace pdeface

#define PDEFACE_RETURN_IF_ERROR(expr)          \
  do {                                         \
    ::pdeface::Status pdeface_status_ = (expr); \
    if (!pdeface_status_.is_ok()) return pdeface_status_; \
  } while (0)

// PDEFACE_ASSIGN_OR_RETURN(auto x, f()): evaluates f() (an Expected<T>) once; on an error
// returns its Status from the enclosing function (which returns Status or any Expected<U>),
// else declares x (or assigns an existing lvalue) from the moved value.
#define PDEFACE_ASSIGN_OR_RETURN(lhs, expr) \
  PDEFACE_ASSIGN_OR_RETURN_IMPL_(PDEFACE_STATUS_CONCAT_(pdeface_expected_, __LINE__), lhs, expr)
#define PDEFACE_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                   \
  if (!tmp) return tmp.status();                       \
  lhs = std::move(tmp).value()
#define PDEFACE_STATUS_CONCAT_(a, b) PDEFACE_STATUS_CONCAT_INNER_(a, b)
#define PDEFACE_STATUS_CONCAT_INNER_(a, b) a##b
