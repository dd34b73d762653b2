#include "api/routes/route_helpers.h"

#include <fmt/format.h>

#include <filesystem>

#include "api/json/record_json.h"
#include "api/requests.h"

namespace handkin::api {

StatusOr<nlohmann::json> JsonBody(const Request& r) {
  return ParseJsonBody(r.body);
}

StatusOr<Page> PageOf(const Request& r, int fallback, int max) {
  Page p;
  p.size = fallback;
  if (auto it = r.query.find("page_size"); it != r.query.end()) {
    HANDKIN_ASSIGN_OR_RETURN(const int64_t n, IntegerParam("page_size", it->second, 1, max));
    p.size = static_cast<int>(n);
  }
  if (auto it = r.query.find("page_token"); it != r.query.end()) p.token = it->second;
  return p;
}

StatusOr<Upload> CheckedUpload(const Request& r) {
  std::optional<std::string> claimed = r.Header("x-content-sha256");
  if (auto it = r.query.find("sha256"); it != r.query.end()) claimed = it->second;
  if (claimed && *claimed != r.body_sha256) {
    std::error_code ec;
    std::filesystem::remove(r.body_file, ec);
    return InvalidArgumentError(
        "upload-checksum-mismatch",
        fmt::format("the body's SHA-256 is {}, not {}", r.body_sha256, *claimed));
  }
  return Upload{r.body_file, r.body_size, r.body_sha256};
}

std::optional<std::string> QueryParam(const Request& r, const std::string& key) {
  const auto it = r.query.find(key);
  if (it == r.query.end()) return std::nullopt;
  return it->second;
}

Response Created(const nlohmann::json& body, const std::string& location) {
  Response r = Response::Json(201, body);
  r.headers.emplace_back("Location", location);
  return r;
}

Response Accepted(const Job& job) {
  Response r = Response::Json(202, JobJson(job));
  r.headers.emplace_back("Location", "/v1/jobs/" + job.id);
  return r;
}

}  // namespace handkin::api
