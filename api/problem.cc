#include "api/problem.h"

#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>
#include <random>

#include "core/util/utf8.h"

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

std::string_view ReasonPhrase(int http_status) {
  switch (http_status) {
    case 400: return "bad_request";
    case 401: return "unauthorized";
    case 403: return "forbidden";
    case 404: return "not_found";
    case 405: return "method_not_allowed";
    case 408: return "request_timeout";
    case 409: return "conflict";
    case 411: return "length_required";
    case 413: return "content_too_large";
    case 415: return "unsupported_media_type";
    case 429: return "too_many_requests";
    case 431: return "request_header_fields_too_large";
    case 499: return "cancelled";
    case 500: return "internal_server_error";
    case 501: return "not_implemented";
    case 503: return "service_unavailable";
    case 504: return "gateway_timeout";
  }
  return "error";
}

namespace {

// A server-side failure's detail names files, SQL or library internals: it goes to the log
// under an incident number, and the client gets the number.
std::string Withheld(const Status& status) {
  thread_local std::mt19937_64 random{std::random_device{}()};
  const std::string incident = fmt::format("{:08x}", static_cast<uint32_t>(random()));
  spdlog::error("incident {}: {}", incident, ValidUtf8(status.ToString().substr(0, 2000)));
  return fmt::format(
      "the server could not complete the request; the details are in its log as incident {}",
      incident);
}

}  // namespace

nlohmann::json ProblemJson(const Status& status, const std::string& instance) {
  const std::string reason =
      status.reason().empty() ? std::string(StatusCodeName(status.code())) : status.reason();
  const int http_status = HttpStatusOf(status.code());
  nlohmann::json j = {
      {"type", kProblemTypeBase + ValidUtf8(reason)},
      {"title", std::string(ReasonPhrase(http_status))},
      {"status", http_status},
      {"detail", http_status >= 500 ? Withheld(status) : ValidUtf8(status.message())},
      {"reason", ValidUtf8(reason)},
  };
  if (!instance.empty()) j["instance"] = ValidUtf8(instance);
  return j;
}

}  // namespace handkin::api
