#include "api/http.h"

#include "api/problem.h"
#include "core/io/json_parse.h"

namespace handkin::api {

std::optional<std::string> Request::Header(const std::string& lower_case_name) const {
  const auto it = headers.find(lower_case_name);
  if (it == headers.end()) return std::nullopt;
  return it->second;
}

Response Response::Json(int status, const nlohmann::json& body) {
  Response r;
  r.status = status;
  r.body = DumpJson(body);
  return r;
}

Response Response::Problem(int http_status, const Status& status, const std::string& instance) {
  Response r;
  r.status = http_status;
  r.content_type = "application/problem+json";
  nlohmann::json j = ProblemJson(status, instance);
  j["title"] = std::string(ReasonPhrase(http_status));
  j["status"] = http_status;
  r.body = DumpJson(j);
  return r;
}

Response Response::Problem(const Status& status, const std::string& instance) {
  return Problem(HttpStatusOf(status.code()), status, instance);
}

namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string Decode(std::string_view s, bool plus_is_space) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const int hi = s[i] == '%' && i + 2 < s.size() ? HexValue(s[i + 1]) : -1;
    const int lo = hi >= 0 ? HexValue(s[i + 2]) : -1;
    if (lo >= 0) {
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (plus_is_space && s[i] == '+') {
      out += ' ';
    } else {
      out += s[i];
    }
  }
  return out;
}

}  // namespace

std::string PercentDecode(std::string_view s) {
  return Decode(s, /*plus_is_space=*/true);
}

std::string PercentDecodePath(std::string_view s) {
  return Decode(s, /*plus_is_space=*/false);
}

std::map<std::string, std::string> ParseQuery(std::string_view query) {
  std::map<std::string, std::string> out;
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    const size_t eq = pair.find('=');
    if (!pair.empty()) {
      out[PercentDecode(pair.substr(0, eq))] =
          eq == std::string_view::npos ? "" : PercentDecode(pair.substr(eq + 1));
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return out;
}

}  // namespace handkin::api
