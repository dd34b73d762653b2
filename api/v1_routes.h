// DESIGN.md's HTTP API (v1): every route, its authentication, request validation and
// responses (201/202 with Location, problem+json errors).
#pragma once

#include "api/backend.h"
#include "api/router.h"

namespace handkin::api {

void AddV1Routes(Router& router, Backend& backend);

}  // namespace handkin::api
