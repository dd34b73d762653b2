// The API as one table: every route's method, path, authentication, body kind, summary and
// handler in one entry. The router (api/router.h) and GET /openapi.json (api/openapi.h) are
// both built from it, so an endpoint cannot be served without being described or described
// without being served (tests/unit/api/route_table_test.cc holds the two together).
//
// The entries live with the resource they serve, one file each under api/routes/:
// hand_routes.cc, posture_routes.cc, mocap_routes.cc, pose_routes.cc, model_routes.cc,
// report_routes.cc, job_routes.cc, viewer_routes.cc, document_routes.cc. A handler does HTTP only - reading
// the path, query and body, calling the Backend, shaping the response; domain work is the
// backend's.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "api/backend.h"
#include "api/http.h"
#include "api/router.h"
#include "core/util/status.h"

namespace handkin::api {

// What a request's body is; decides how the server receives it and how /openapi.json
// describes it.
enum class BodyKind {
  kNone,
  kJson,       // application/json, read into memory (bounded by the server)
  kFile,       // the raw body is a file (a volume, a marker file), streamed to disk first
  kMultipart,  // multipart/form-data with files (the web form), streamed to disk first
};

// One call of a handler: the request, its path parameters, and (on authenticated routes)
// who made it - already authenticated from the headers before the body was read.
struct Call {
  const Request& request;
  const PathParams& params;
  const Principal* principal;  // null on public routes

  const std::string& Param(const std::string& name) const { return params.at(name); }
  const Principal& who() const { return *principal; }
};

// A handler answers with a Response or a Status; a Status becomes problem+json.
using RouteHandler = std::function<StatusOr<Response>(const Call&)>;

struct RouteEntry {
  std::string method;   // upper case: "GET", "PUT", ...
  std::string path;     // a pattern, parameters in braces: "/v1/hands/{hand}"
  std::string summary;  // one line for /openapi.json: what it does, its query and body
  int success = 200;    // the status of a successful answer
  BodyKind body = BodyKind::kNone;
  bool authenticated = true;
  // May take long (validating a volume, building a bundle): run off the server's I/O threads
  // so that health checks and polls are answered meanwhile. Uploads always are.
  bool offload = false;
  RouteHandler handler;
};

using RouteTable = std::vector<RouteEntry>;

// Each resource's entries (api/routes/*_routes.cc). The handlers keep a reference to the
// backend, which must outlive them.
void AppendHandRoutes(Backend& backend, RouteTable* table);
void AppendPostureRoutes(Backend& backend, RouteTable* table);
void AppendMocapRoutes(Backend& backend, RouteTable* table);
void AppendPoseRoutes(Backend& backend, RouteTable* table);
void AppendModelRoutes(Backend& backend, RouteTable* table);
void AppendReportRoutes(Backend& backend, RouteTable* table);
void AppendJobRoutes(Backend& backend, RouteTable* table);
void AppendViewerRoutes(Backend& backend, RouteTable* table);
// GET /healthz, GET /openapi.json and GET / (the web form). /openapi.json answers with
// `*openapi`, which the caller fills once the whole table is known.
void AppendDocumentRoutes(std::shared_ptr<const nlohmann::json> openapi, RouteTable* table);

// Every route of the v1 API, the documents' included, in the order /openapi.json lists them.
RouteTable V1RouteTable(Backend& backend);

// Adds every entry of `table` to `router` (the router keeps copies of the handlers);
// authenticated entries check bearer tokens with the backend, which must outlive the router.
void AddRoutes(const RouteTable& table, Backend& backend, Router& router);

}  // namespace handkin::api
