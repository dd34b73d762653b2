// GET /openapi.json: the API described in OpenAPI 3.0, built from the route table that also
// builds the router (api/routes/route_table.h), so the two cannot drift apart.
#pragma once

#include <nlohmann/json.hpp>

#include "api/routes/route_table.h"

namespace handkin::api {

nlohmann::json OpenApiDocument(const RouteTable& table);

}  // namespace handkin::api
