#include "api/problem.h"

#include <nlohmann/json.hpp>

namespace handkin::api {

int HttpStatusOf(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return 200;
    case StatusCode::kInvalidArgument: return 400;
    case StatusCode::kOutOfRange: return 400;
    case StatusCode::kNotFound: return 404;
    case StatusCode::kAlreadyExists: return 409;
    case StatusCode::kFailedPrecondition: return 409;
    case StatusCode::kAborted: return 409;
    case StatusCode::kResourceExhausted: return 413;
    case StatusCode::kUnauthenticated: return 401;
    case StatusCode::kPermissionDenied: return 403;
    case StatusCode::kCancelled: return 499;
    case StatusCode::kDeadlineExceeded: return 504;
    case StatusCode::kUnimplemented: return 501;
    case StatusCode::kUnavailable: return 503;
    case StatusCode::kDataLoss: return 500;
    case StatusCode::kInternal: return 500;
  }
  return 500;
}

nlohmann::json ProblemJson(const Status& status, const std::string& instance) {
  const std::string reason =
      status.reason().empty() ? std::string(StatusCodeName(status.code())) : status.reason();
  nlohmann::json j = {
      {"type", kProblemTypeBase + reason},
      {"title", std::string(StatusCodeName(status.code()))},
      {"status", HttpStatusOf(status.code())},
      {"detail", status.message()},
      {"reason", reason},
  };
  if (!instance.empty()) j["instance"] = instance;
  return j;
}

}  // namespace handkin::api
