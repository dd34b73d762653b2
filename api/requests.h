// The API's request bodies and query parameters, checked before anything acts on them. Each
// numeric parameter has a documented range (README, /openapi.json); outside it the answer is
// a 400 with the parameter named. Pure functions of the request: the fuzzers call them.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "core/util/status.h"

namespace handkin::api {

// A JSON request body: an object (an empty body is {}), at most kMaxJsonDepth deep.
// "json-malformed", "json-too-deep".
StatusOr<nlohmann::json> ParseJsonBody(std::string_view body);

// Ranges of POST /v1/hands/{hand}/registrations.
inline constexpr int64_t kMaxRepeats = 10000;
inline constexpr int64_t kMaxSeed = 2147483647;

// POST /v1/hands/{hand}/registrations: {"reference_posture"?, "repeats"? (1..kMaxRepeats),
// "seed"? (0..kMaxSeed)} -> the job's params (without the reference posture, which the
// backend resolves). "registration-invalid".
StatusOr<nlohmann::json> RegistrationParams(const nlohmann::json& body);

// An integer query parameter in [min, max]; "query-invalid" naming `key` otherwise.
StatusOr<int64_t> IntegerParam(std::string_view key, std::string_view text, int64_t min,
                               int64_t max);

// A yes/no query parameter: "1" or "true", "0" or "false"; "query-invalid" naming `key`
// otherwise.
StatusOr<bool> BooleanParam(std::string_view key, std::string_view text);

}  // namespace handkin::api
