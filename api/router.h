// Routes (method, path pattern) to handlers. Patterns name their parameters in braces:
// "/v1/hands/{hand}/postures/{posture}/labels". An unknown path is 404 `route-not-found`, a
// known path with another method 405 `method-not-allowed` (with Allow).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "api/http.h"

namespace handkin::api {

using PathParams = std::map<std::string, std::string>;
using Handler = std::function<Response(const Request&, const PathParams&)>;

class Router {
 public:
  // `upload`: the body is a file, streamed to disk by the server before the handler runs.
  void Add(std::string method, std::string pattern, Handler handler, bool upload = false);
  Response Route(const Request& request) const;
  bool IsUpload(const std::string& method, const std::string& path) const;

 private:
  struct Route_ {
    std::string method;
    std::vector<std::string> segments;
    Handler handler;
    bool upload;
  };
  const Route_* Find(const std::string& method, const std::string& path, PathParams* params,
                     std::vector<std::string>* allowed) const;
  std::vector<Route_> routes_;
};

}  // namespace handkin::api
