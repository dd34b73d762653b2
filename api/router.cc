#include "api/router.h"

#include <fmt/format.h>

namespace handkin::api {
namespace {

std::vector<std::string> Split(const std::string& path) {
  std::vector<std::string> out;
  size_t start = 1;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    out.push_back(
        path.substr(start, slash == std::string::npos ? std::string::npos : slash - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return out;
}

bool Match(const std::vector<std::string>& pattern, const std::vector<std::string>& path,
           PathParams* params) {
  if (pattern.size() != path.size()) return false;
  PathParams found;
  for (size_t i = 0; i < pattern.size(); ++i) {
    const std::string& p = pattern[i];
    if (p.size() > 2 && p.front() == '{' && p.back() == '}') {
      if (path[i].empty()) return false;
      found[p.substr(1, p.size() - 2)] = PercentDecodePath(path[i]);
    } else if (p != path[i]) {
      return false;
    }
  }
  if (params) *params = std::move(found);
  return true;
}

}  // namespace

void Router::Add(std::string method, std::string pattern, Handler handler, RouteOptions options) {
  routes_.push_back({std::move(method), Split(pattern), std::move(handler), options});
}

void Router::SetAuthenticator(Authenticator authenticator) {
  authenticator_ = std::move(authenticator);
}

const Router::Route_* Router::Find(const std::string& method, const std::string& path,
                                   PathParams* params, std::vector<std::string>* allowed) const {
  const std::vector<std::string> segments = Split(path);
  for (const Route_& r : routes_) {
    if (!Match(r.segments, segments, nullptr)) continue;
    if (r.method == method) {
      Match(r.segments, segments, params);
      return &r;
    }
    if (allowed) allowed->push_back(r.method);
  }
  return nullptr;
}

Response Router::NotRouted(const Request& request, const std::vector<std::string>& allowed) const {
  if (!allowed.empty()) {
    std::string allow;
    for (const std::string& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    Response res = Response::Problem(405,
                                     Status(StatusCode::kInvalidArgument, "method-not-allowed",
                                            fmt::format("{} does not take {} (allowed: {})",
                                                        request.path, request.method, allow)),
                                     request.path);
    res.headers.emplace_back("Allow", allow);
    return res;
  }
  return Response::Problem(
      NotFoundError("route-not-found", fmt::format("no endpoint {}", request.path)), request.path);
}

RouteCheck Router::Check(const Request& head) const {
  RouteCheck check;
  std::vector<std::string> allowed;
  const Route_* r = Find(head.method, head.path, nullptr, &allowed);
  if (!r) {
    check.refusal = NotRouted(head, allowed);
    return check;
  }
  check.options = r->options;
  if (!r->options.authenticated) return check;
  StatusOr<Principal> who = authenticator_
                                ? authenticator_(head)
                                : StatusOr<Principal>(Status(StatusCode::kUnauthenticated,
                                                             "token-invalid", "no authenticator"));
  if (!who.ok()) {
    Response res = Response::Problem(who.status(), head.path);
    res.headers.emplace_back("WWW-Authenticate", "Bearer");
    check.refusal = std::move(res);
    return check;
  }
  check.principal = *std::move(who);
  return check;
}

Response Router::Route(const Request& request) const {
  PathParams params;
  std::vector<std::string> allowed;
  if (const Route_* r = Find(request.method, request.path, &params, &allowed))
    return r->handler(request, params);
  return NotRouted(request, allowed);
}

bool Router::IsUpload(const std::string& method, const std::string& path) const {
  const Route_* r = Find(method, path, nullptr, nullptr);
  return r && r->options.upload;
}

}  // namespace handkin::api
