#include "core/util/status.h"

namespace handkin {

std::string_view StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid_argument";
    case StatusCode::kNotFound: return "not_found";
    case StatusCode::kAlreadyExists: return "already_exists";
    case StatusCode::kFailedPrecondition: return "failed_precondition";
    case StatusCode::kOutOfRange: return "out_of_range";
    case StatusCode::kResourceExhausted: return "resource_exhausted";
    case StatusCode::kUnauthenticated: return "unauthenticated";
    case StatusCode::kPermissionDenied: return "permission_denied";
    case StatusCode::kCancelled: return "cancelled";
    case StatusCode::kDeadlineExceeded: return "deadline_exceeded";
    case StatusCode::kAborted: return "aborted";
    case StatusCode::kUnimplemented: return "unimplemented";
    case StatusCode::kDataLoss: return "data_loss";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kInternal: return "internal";
  }
  return "unknown";
}

Status::Status(StatusCode code, std::string reason, std::string message)
    : code_(code), reason_(std::move(reason)), message_(std::move(message)) {}

std::string Status::ToString() const {
  if (ok()) return "ok";
  std::string out(StatusCodeName(code_));
  if (!reason_.empty()) out += " [" + reason_ + "]";
  out += ": " + message_;
  return out;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  return Status(code_, reason_, std::string(context) + ": " + message_);
}

Status InvalidArgumentError(std::string reason, std::string message) {
  return Status(StatusCode::kInvalidArgument, std::move(reason), std::move(message));
}
Status NotFoundError(std::string reason, std::string message) {
  return Status(StatusCode::kNotFound, std::move(reason), std::move(message));
}
Status FailedPreconditionError(std::string reason, std::string message) {
  return Status(StatusCode::kFailedPrecondition, std::move(reason), std::move(message));
}
Status OutOfRangeError(std::string reason, std::string message) {
  return Status(StatusCode::kOutOfRange, std::move(reason), std::move(message));
}
Status ResourceExhaustedError(std::string reason, std::string message) {
  return Status(StatusCode::kResourceExhausted, std::move(reason), std::move(message));
}
Status UnimplementedError(std::string reason, std::string message) {
  return Status(StatusCode::kUnimplemented, std::move(reason), std::move(message));
}
Status CancelledError(std::string message) {
  return Status(StatusCode::kCancelled, "cancelled", std::move(message));
}
Status InternalError(std::string message) {
  return Status(StatusCode::kInternal, "internal", std::move(message));
}
Status DataLossError(std::string reason, std::string message) {
  return Status(StatusCode::kDataLoss, std::move(reason), std::move(message));
}
Status UnavailableError(std::string reason, std::string message) {
  return Status(StatusCode::kUnavailable, std::move(reason), std::move(message));
}

Status WithMessageReplaced(const Status& s, std::string_view from, std::string_view to) {
  if (s.ok() || from.empty()) return s;
  std::string message = s.message();
  for (size_t at = message.find(from); at != std::string::npos; at = message.find(from, at)) {
    message.replace(at, from.size(), to);
    at += to.size();
  }
  return Status(s.code(), s.reason(), std::move(message));
}

}  // namespace handkin
