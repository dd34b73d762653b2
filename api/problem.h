// Errors over HTTP: a Status becomes an RFC 9457 problem+json document.
//
// The `type` is stable per kind of error: "https://handkin.dev/problems/<reason>", where the
// reason is the Status's own slug ("volume-truncated"). Clients switch on `type`; `title`
// and `detail` are for people.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>

#include "core/util/status.h"

namespace handkin::api {

inline constexpr const char* kProblemTypeBase = "https://handkin.dev/problems/";

// The HTTP status for a code: kInvalidArgument 422 for well-formed requests whose content is
// wrong (a bad volume) is decided by the caller; this gives the default mapping.
int HttpStatusOf(StatusCode code);
// A problem's title: its HTTP status's reason phrase in snake case ("not_found",
// "content_too_large"; RFC 9110), the same for every problem of that status.
std::string_view ReasonPhrase(int http_status);

// {"type", "title", "status", "detail", "reason"}; `instance` added when non-empty.
nlohmann::json ProblemJson(const Status& status, const std::string& instance = "");

}  // namespace handkin::api
