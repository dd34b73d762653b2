// HTTP requests and responses as the API's handlers see them: no sockets, no Beast. The
// server (server/http/) fills a Request from the wire - small bodies in `body`, uploads
// already streamed to a file - and writes the Response back.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/util/status.h"

namespace handkin::api {

// Who a request is made by, once its bearer token is checked.
struct Principal {
  std::string id;
  std::string name;
  bool is_admin = false;
};

struct Request {
  std::string method;  // "GET"
  std::string path;    // "/v1/hands/h1", without the query
  std::map<std::string, std::string> query;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;                            // small bodies (JSON)
  // An upload, streamed to disk by the server: its file, size and SHA-256.
  std::string body_file;
  int64_t body_size = 0;
  std::string body_sha256;
  // Set by the server when the router authenticated the request from its headers, before
  // reading its body (Router::Check); handlers then use it instead of checking again.
  std::optional<Principal> principal;

  std::optional<std::string> Header(const std::string& lower_case_name) const;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;
  std::string body;
  std::string body_file;  // sent instead of `body` when set (downloads)

  static Response Json(int status, const nlohmann::json& body);
  static Response Problem(const Status& status, const std::string& instance);
  static Response Problem(int http_status, const Status& status, const std::string& instance);
};

// Splits "a=1&b=x%20y" into a map (percent-decoded, '+' a space as in form encoding; the last
// of repeated keys wins). Keys and values are bytes: callers check what they accept.
std::map<std::string, std::string> ParseQuery(std::string_view query);
// A query component: %XX decoded and '+' read as a space (application/x-www-form-urlencoded).
std::string PercentDecode(std::string_view s);
// A path segment (RFC 3986): %XX decoded; '+' is a plus.
std::string PercentDecodePath(std::string_view s);

}  // namespace handkin::api
