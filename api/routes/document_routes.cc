// What needs no token: the health check, this API's OpenAPI description and the web form.
#include <nlohmann/json.hpp>

#include "api/routes/route_table.h"
#include "api/web_form.h"

namespace handkin::api {

void AppendDocumentRoutes(std::shared_ptr<const nlohmann::json> openapi, RouteTable* table) {
  table->push_back({
      .method = "GET",
      .path = "/healthz",
      .summary = "Liveness",
      .authenticated = false,
      .handler = [](const Call&) -> StatusOr<Response> {
        return Response::Json(200, {{"status", "ok"}});
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/openapi.json",
      .summary = "This document",
      .authenticated = false,
      .handler = [openapi = std::move(openapi)](const Call&) -> StatusOr<Response> {
        return Response::Json(200, *openapi);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/",
      .summary = "The web form",
      .authenticated = false,
      .handler = [](const Call&) -> StatusOr<Response> {
        Response r;
        r.content_type = "text/html; charset=utf-8";
        r.body = std::string(WebFormHtml());
        return r;
      },
  });
}

}  // namespace handkin::api
