#include "api/openapi.h"

#include <cctype>
#include <string>
#include <vector>

namespace handkin::api {
namespace {

nlohmann::json ParametersOf(const std::string& path) {
  nlohmann::json params = nlohmann::json::array();
  size_t at = 0;
  while ((at = path.find('{', at)) != std::string::npos) {
    const size_t end = path.find('}', at);
    params.push_back({{"name", path.substr(at + 1, end - at - 1)},
                      {"in", "path"},
                      {"required", true},
                      {"schema", {{"type", "string"}}}});
    at = end;
  }
  return params;
}

// How /openapi.json names a body kind (null: no body).
const char* MediaTypeOf(BodyKind body) {
  switch (body) {
    case BodyKind::kNone: return nullptr;
    case BodyKind::kJson: return "application/json";
    case BodyKind::kFile: return "application/octet-stream";
    case BodyKind::kMultipart: return "multipart/form-data";
  }
  return nullptr;
}

}  // namespace

nlohmann::json OpenApiDocument(const RouteTable& table) {
  nlohmann::json paths = nlohmann::json::object();
  const nlohmann::json problem = {
      {"description", "An error (RFC 9457); `type` is stable per kind"},
      {"content",
       {{"application/problem+json", {{"schema", {{"$ref", "#/components/schemas/Problem"}}}}}}}};
  for (const RouteEntry& route : table) {
    nlohmann::json o = {
        {"summary", route.summary},
        {"parameters", ParametersOf(route.path)},
        {"responses",
         {{std::to_string(route.success), {{"description", "success"}}}, {"default", problem}}}};
    if (route.authenticated) o["security"] = {{{"bearer", nlohmann::json::array()}}};
    if (const char* media = MediaTypeOf(route.body)) {
      const bool json = route.body == BodyKind::kJson;
      o["requestBody"] = {
          {"required", !json},
          {"content",
           {{media,
             {{"schema", json ? nlohmann::json{{"type", "object"}}
                              : nlohmann::json{{"type", "string"}, {"format", "binary"}}}}}}}};
    }
    std::string method = route.method;
    for (char& ch : method) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    paths[route.path][method] = o;
  }
  return {{"openapi", "3.0.3"},
          {"info",
           {{"title", "handkin"},
            {"version", "1"},
            {"description",
             "Skeletal hand movement models from MRI (Stillfried et al.): upload segmented "
             "postures, register, fit, download."}}},
          {"paths", paths},
          {"components",
           {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
            {"schemas",
             {{"Problem",
               {{"type", "object"},
                {"properties",
                 {{"type", {{"type", "string"}}},
                  {"title", {{"type", "string"}}},
                  {"status", {{"type", "integer"}}},
                  {"detail", {{"type", "string"}}},
                  {"instance", {{"type", "string"}}}}}}}}}}}};
}

}  // namespace handkin::api
