// Status and StatusOr<T>: the one error type carried across handkin's layers.
//
// Modelled on absl::Status. A Status is either OK or carries
//   - a StatusCode, the broad kind of failure (it maps to an HTTP status in api/),
//   - a reason, a short stable slug naming the precise kind of problem
//     ("volume-truncated", "labels-missing", ...). Clients, tests and the problem+json
//     `type` rely on the reason; it never changes once published,
//   - a message for people: one line saying what is wrong and, where possible, what to do.
//
// Errors are values: functions that can fail on bad input return Status or StatusOr<T>.
// Exceptions are reserved for programming errors and exhaustion (std::bad_alloc).
#pragma once

#include <cassert>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace handkin {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // the input is malformed or inconsistent (HTTP 400/422)
  kNotFound,            // a named thing does not exist (404)
  kAlreadyExists,       // creating something that exists (409)
  kFailedPrecondition,  // the system is not in a state that allows the operation (409)
  kOutOfRange,          // a value outside its allowed range (400)
  kResourceExhausted,   // a size or quota limit (413)
  kUnauthenticated,     // no or bad credentials (401)
  kPermissionDenied,    // authenticated but not allowed (403)
  kCancelled,           // the operation was cancelled by its caller
  kDeadlineExceeded,    // a timeout
  kAborted,             // a conflict with a concurrent change; retry the whole operation (409)
  kUnimplemented,       // not supported (501)
  kDataLoss,            // unrecoverable corruption of stored data
  kUnavailable,         // transient; retrying may help (503)
  kInternal,            // a bug or an unexpected failure of a library (500)
};

// Stable lower-case name of a code ("invalid_argument").
std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  // OK.
  Status() = default;
  Status(StatusCode code, std::string reason, std::string message);

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& reason() const { return reason_; }
  const std::string& message() const { return message_; }

  // "invalid_argument [volume-truncated]: the file ends after 1200 of 4096 data bytes".
  std::string ToString() const;

  // Returns a copy whose message is "context: message"; code and reason are kept.
  Status WithContext(std::string_view context) const;

  friend bool operator==(const Status& a, const Status& b) {
    return a.code_ == b.code_ && a.reason_ == b.reason_ && a.message_ == b.message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string reason_;
  std::string message_;
};

Status InvalidArgumentError(std::string reason, std::string message);
Status NotFoundError(std::string reason, std::string message);
Status FailedPreconditionError(std::string reason, std::string message);
Status OutOfRangeError(std::string reason, std::string message);
Status ResourceExhaustedError(std::string reason, std::string message);
Status UnimplementedError(std::string reason, std::string message);
Status CancelledError(std::string message);
Status InternalError(std::string message);
Status DataLossError(std::string reason, std::string message);
Status UnavailableError(std::string reason, std::string message);

// `s` with every `from` in its message replaced by `to` (a server's own path by what the file
// is, before a problem leaves the process); an empty `from` changes nothing.
Status WithMessageReplaced(const Status& s, std::string_view from, std::string_view to);

// Either a T or a non-OK Status. Accessing the value of an error is a programming error.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : state_(std::move(value)) {}        // NOLINT(google-explicit-constructor)
  StatusOr(Status status) : state_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(state_).ok() && "StatusOr built from an OK Status");
  }

  bool ok() const { return std::holds_alternative<T>(state_); }
  Status status() const { return ok() ? Status::Ok() : std::get<Status>(state_); }

  T& value() & { return std::get<T>(state_); }
  const T& value() const& { return std::get<T>(state_); }
  T&& value() && { return std::get<T>(std::move(state_)); }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<Status, T> state_;
};

}  // namespace handkin

#define HANDKIN_STATUS_CONCAT_INNER(a, b) a##b
#define HANDKIN_STATUS_CONCAT(a, b) HANDKIN_STATUS_CONCAT_INNER(a, b)

// Returns from the enclosing function if `expr` (a Status) is not OK.
#define HANDKIN_RETURN_IF_ERROR(expr)                          \
  do {                                                         \
    ::handkin::Status handkin_status_tmp_ = (expr);            \
    if (!handkin_status_tmp_.ok()) return handkin_status_tmp_; \
  } while (false)

// `HANDKIN_ASSIGN_OR_RETURN(auto x, MakeX());` binds the value or returns the error.
#define HANDKIN_ASSIGN_OR_RETURN(lhs, expr) \
  HANDKIN_ASSIGN_OR_RETURN_IMPL(HANDKIN_STATUS_CONCAT(handkin_statusor_, __LINE__), lhs, expr)
#define HANDKIN_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.ok()) return tmp.status();                 \
  lhs = std::move(tmp).value()
