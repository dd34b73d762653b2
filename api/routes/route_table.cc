#include "api/routes/route_table.h"

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>

#include "api/openapi.h"

namespace handkin::api {
namespace {

Status Unauthenticated(std::string reason, std::string message) {
  return Status(StatusCode::kUnauthenticated, std::move(reason), std::move(message));
}

// The bearer token's principal, or the problem to answer with. The scheme is matched without
// regard to case (RFC 9110, 11.1), the token after one or more spaces.
StatusOr<Principal> Authenticate(const Request& r, Backend& backend) {
  const auto header = r.Header("authorization");
  if (!header) return Unauthenticated("token-missing", "Authorization: Bearer <token> required");
  constexpr std::string_view kBearer = "bearer";
  const std::string_view h = *header;
  const bool bearer = h.size() > kBearer.size() + 1 && (h[kBearer.size()] == ' ') &&
                      std::equal(kBearer.begin(), kBearer.end(), h.begin(), [](char a, char b) {
                        return a == std::tolower(static_cast<unsigned char>(b));
                      });
  const size_t token_at = bearer ? h.find_first_not_of(' ', kBearer.size()) : std::string::npos;
  if (token_at == std::string::npos)
    return Unauthenticated("token-invalid", "the Authorization header must be 'Bearer <token>'");
  return backend.Authenticate(std::string(h.substr(token_at)));
}

// The entry's handler as the router calls it: the principal (decided from the headers before
// the body was read, Router::Check), the handler, its Status mapped to problem+json.
Handler Wrap(const RouteEntry& entry, Backend& backend) {
  return [handler = entry.handler, authenticated = entry.authenticated, &backend](
             const Request& r, const PathParams& params) {
    std::optional<Principal> who;
    if (authenticated) {
      StatusOr<Principal> p =
          r.principal ? StatusOr<Principal>(*r.principal) : Authenticate(r, backend);
      if (!p.ok()) {
        Response res = Response::Problem(p.status(), r.path);
        res.headers.emplace_back("WWW-Authenticate", "Bearer");
        return res;
      }
      who = *std::move(p);
    }
    StatusOr<Response> res = handler(Call{r, params, who ? &*who : nullptr});
    if (!res.ok()) return Response::Problem(res.status(), r.path);
    return *std::move(res);
  };
}

}  // namespace

RouteTable V1RouteTable(Backend& backend) {
  RouteTable table;
  auto openapi = std::make_shared<nlohmann::json>();
  AppendDocumentRoutes(openapi, &table);
  AppendHandRoutes(backend, &table);
  AppendPostureRoutes(backend, &table);
  AppendMocapRoutes(backend, &table);
  AppendPoseRoutes(backend, &table);
  AppendModelRoutes(backend, &table);
  AppendReportRoutes(backend, &table);
  AppendJobRoutes(backend, &table);
  AppendViewerRoutes(backend, &table);
  *openapi = OpenApiDocument(table);
  return table;
}

void AddRoutes(const RouteTable& table, Backend& backend, Router& router) {
  router.SetAuthenticator([&backend](const Request& r) { return Authenticate(r, backend); });
  for (const RouteEntry& entry : table) {
    const bool upload = entry.body == BodyKind::kFile || entry.body == BodyKind::kMultipart;
    router.Add(entry.method, entry.path, Wrap(entry, backend),
               {.upload = upload,
                .authenticated = entry.authenticated,
                .offload = upload || entry.offload});
  }
}

}  // namespace handkin::api
