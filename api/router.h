// Routes (method, path pattern) to handlers. Patterns name their parameters in braces:
// "/v1/hands/{hand}/postures/{posture}/labels". An unknown path is 404 `route-not-found`, a
// known path with another method 405 `method-not-allowed` (with Allow).
//
// The server asks Check() as soon as a request's headers have arrived: the route, and for
// routes that need a principal its authentication, are decided before a byte of the body is
// read, so an unauthenticated or misdirected upload is answered (401/404/405) without being
// received. Route() then runs the handler with the whole request.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "api/http.h"
#include "core/util/status.h"

namespace handkin::api {

using PathParams = std::map<std::string, std::string>;
using Handler = std::function<Response(const Request&, const PathParams&)>;
// Checks a request's credentials (its headers only): the principal, or kUnauthenticated.
using Authenticator = std::function<StatusOr<Principal>(const Request&)>;

struct RouteOptions {
  // The body is a file, streamed to disk by the server before the handler runs.
  bool upload = false;
  // The request needs a principal (Check authenticates it before the body is read).
  bool authenticated = true;
  // The handler may take long (validating a volume, building a bundle): the server runs it
  // off its I/O threads, so that health checks and status polls are answered meanwhile.
  bool offload = false;
};

// What the headers alone decide.
struct RouteCheck {
  // Set when the request is refused as it stands (404, 405, 401): send it, read no body.
  std::optional<Response> refusal;
  RouteOptions options;
  std::optional<Principal> principal;  // for authenticated routes
};

class Router {
 public:
  void Add(std::string method, std::string pattern, Handler handler, RouteOptions options = {});
  // Who checks bearer tokens; without one, authenticated routes are refused in Check().
  void SetAuthenticator(Authenticator authenticator);

  RouteCheck Check(const Request& head) const;
  Response Route(const Request& request) const;
  bool IsUpload(const std::string& method, const std::string& path) const;

 private:
  struct Route_ {
    std::string method;
    std::vector<std::string> segments;
    Handler handler;
    RouteOptions options;
  };
  const Route_* Find(const std::string& method, const std::string& path, PathParams* params,
                     std::vector<std::string>* allowed) const;
  Response NotRouted(const Request& request, const std::vector<std::string>& allowed) const;
  std::vector<Route_> routes_;
  Authenticator authenticator_;
};

}  // namespace handkin::api
