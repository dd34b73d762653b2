// What the route files share: reading a JSON body, a page, an upload; the 201 and 202
// answers. Internal to api/routes/.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "api/backend.h"
#include "api/http.h"
#include "core/util/status.h"

namespace handkin::api {

// The body as a JSON value (bounded depth and size; "json-invalid" otherwise).
StatusOr<nlohmann::json> JsonBody(const Request& r);

// page_size (default `fallback`, 1 to `max`) and page_token from the query.
StatusOr<Page> PageOf(const Request& r, int fallback = 50, int max = 500);

// The streamed body as an Upload, after checking the checksum a client may claim for it
// (?sha256= or X-Content-SHA256): a body damaged on the way is removed and refused
// ("upload-checksum-mismatch"), not stored.
StatusOr<Upload> CheckedUpload(const Request& r);

// An optional query parameter.
std::optional<std::string> QueryParam(const Request& r, const std::string& key);

// 201 with Location, 202 with the job (its JSON) and its Location.
Response Created(const nlohmann::json& body, const std::string& location);
Response Accepted(const Job& job);

// {key: [encode(item)...], "next_page_token": token or null}: a list as the API answers.
template <typename T, typename Encode>
nlohmann::json PagedJson(const char* key, const Paged<T>& page, Encode encode) {
  nlohmann::json items = nlohmann::json::array();
  for (const T& item : page.items) items.push_back(encode(item));
  return {{key, std::move(items)},
          {"next_page_token",
           page.next_page_token ? nlohmann::json(*page.next_page_token) : nlohmann::json(nullptr)}};
}

}  // namespace handkin::api
