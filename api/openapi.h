// GET /openapi.json: the API described in OpenAPI 3.0, and GET /: the web form.
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

#include "api/router.h"

namespace handkin::api {

nlohmann::json OpenApiDocument();
std::string_view WebFormHtml();

// Adds GET /openapi.json and GET / (neither needs a token: the form asks for one).
void AddDocumentRoutes(Router& router);

}  // namespace handkin::api
