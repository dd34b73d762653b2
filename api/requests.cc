#include "api/requests.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "core/io/json_parse.h"
#include "core/util/utf8.h"

namespace handkin::api {

StatusOr<nlohmann::json> ParseJsonBody(std::string_view body) {
  if (body.empty()) return nlohmann::json::object();
  auto parsed = ParseJson(body);
  if (!parsed.ok()) return parsed.status();
  if (!parsed->is_object())
    return InvalidArgumentError("json-malformed", "the request body must be a JSON object");
  return parsed;
}

StatusOr<nlohmann::json> RegistrationParams(const nlohmann::json& body) {
  nlohmann::json params = nlohmann::json::object();
  if (!body.is_object())
    return InvalidArgumentError("registration-invalid", "the request is a JSON object");
  if (body.contains("reference_posture") && !body["reference_posture"].is_string() &&
      !body["reference_posture"].is_null()) {
    return InvalidArgumentError("registration-invalid", "reference_posture must be a string");
  }
  if (body.contains("repeats")) {
    HANDKIN_ASSIGN_OR_RETURN(
        params["repeats"], IntegerMember(body, "repeats", 1, kMaxRepeats, "registration-invalid"));
  }
  if (body.contains("seed")) {
    HANDKIN_ASSIGN_OR_RETURN(params["seed"],
                             IntegerMember(body, "seed", 0, kMaxSeed, "registration-invalid"));
  }
  return params;
}

StatusOr<int64_t> IntegerParam(std::string_view key, std::string_view text, int64_t min,
                               int64_t max) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || v < min || v > max) {
    return InvalidArgumentError("query-invalid",
                                fmt::format("{} '{}' must be an integer from {} to {}", key,
                                            ValidUtf8(text.substr(0, 64)), min, max));
  }
  return v;
}

StatusOr<bool> BooleanParam(std::string_view key, std::string_view text) {
  if (text == "1" || text == "true") return true;
  if (text == "0" || text == "false") return false;
  return InvalidArgumentError(
      "query-invalid", fmt::format("{} '{}' must be 1 or 0", key, ValidUtf8(text.substr(0, 64))));
}

}  // namespace handkin::api
