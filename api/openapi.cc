#include "api/openapi.h"

#include <string>
#include <vector>

namespace handkin::api {
namespace {

struct Operation {
  const char* method;
  const char* path;
  const char* summary;
  int success;
  const char* body;  // "json", "file" or nullptr
};

// Every endpoint of DESIGN.md's table, in its order.
const std::vector<Operation>& Operations() {
  static const std::vector<Operation> ops = {
      {"get", "/healthz", "Liveness", 200, nullptr},
      {"get", "/openapi.json", "This document", 200, nullptr},
      {"get", "/", "The web form", 200, nullptr},
      {"post", "/v1/hands", "Create a hand {name, reference_posture?, description?}", 201, "json"},
      {"get", "/v1/hands", "List your hands (page_size 1-500, default 50; page_token)", 200,
       nullptr},
      {"get", "/v1/hands/{hand}", "Read a hand", 200, nullptr},
      {"delete", "/v1/hands/{hand}", "Delete a hand with its postures, poses and models", 204,
       nullptr},
      {"put", "/v1/hands/{hand}/postures/{posture}/labels",
       "Upload a posture's label map (.nii, .nii.gz, .nrrd, .seg.nrrd) as the raw body; "
       "query labels=MC1:1,PP1:2,... overrides the mapping",
       200, "file"},
      {"put", "/v1/hands/{hand}/postures/{posture}/image",
       "Upload a posture's grey-value image on the label map's grid", 200, "file"},
      {"post", "/v1/hands/{hand}/postures",
       "multipart/form-data: a posture field and labels and/or image files (the web form)", 200,
       "file"},
      {"put", "/v1/hands/{hand}/mocap",
       "Upload a motion capture recording (TRC, or CSV Frame,Time,M_X,M_Y,M_Z,...); query "
       "reference_frame|reference_time, frames=2,3,...|times=... (each within 1e9), "
       "markers=PP2=a,b,c;PALM=...; "
       "answers with the segments and postures found",
       200, "file"},
      {"get", "/v1/hands/{hand}/mocap", "The recording's segments, postures and segment poses", 200,
       nullptr},
      {"get", "/v1/hands/{hand}/postures",
       "Postures: files, bones found, problems (page_size 1-1000, default 200)", 200, nullptr},
      {"get", "/v1/hands/{hand}/postures/{posture}", "One posture", 200, nullptr},
      {"post", "/v1/hands/{hand}/registrations",
       "Register every posture not yet registered {reference_posture?, repeats? (1-10000), "
       "seed? (0-2147483647)}: a job; while one is queued or running, that job",
       202, "json"},
      {"get", "/v1/jobs/{job}", "A job: state, progress, result or error", 200, nullptr},
      {"delete", "/v1/jobs/{job}", "Cancel a job", 200, nullptr},
      {"get", "/v1/hands/{hand}/poses",
       "Every bone pose of the hand (page_size 1-5000, default 2000)", 200, nullptr},
      {"put", "/v1/hands/{hand}/poses/{posture}/{bone}",
       "Review a pose: {cluster: k} or {discard: true}", 200, "json"},
      {"post", "/v1/hands/{hand}/models",
       "Fit a model {source? (mri|mocap), preset? (simple|intermediate|complex|mocap) | "
       "rot_limit_deg, trans_limit_mm; joint_types?}: a job",
       202, "json"},
      {"get", "/v1/models/{model}", "A fitted model", 200, nullptr},
      {"post", "/v1/models/{model}/pose",
       "Forward kinematics: {coordinates: {MCP2_flexion: 30, ...}} (deg) -> every bone's pose", 200,
       "json"},
      {"get", "/v1/models/{model}/osim",
       "The OpenSim bundle: a zip of <name>/<name>.osim and <name>/Geometry/<BONE>.vtp", 200,
       nullptr},
      {"get", "/v1/models/{model}/report",
       "Discrepancy report, ?format=json|csv|html (one self-contained page with SVG plots); "
       "?mocap=<model> adds the MRI-versus-MoCap comparison",
       200, nullptr},
      {"get", "/v1/models/{model}/comparison",
       "MRI versus MoCap: ?mocap=<model fitted to motion capture>, ?format=json|html; mean "
       "residuals of single joints and whole fingers per source, n, Student's t-test p-values",
       200, nullptr},
  };
  return ops;
}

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

}  // namespace

nlohmann::json OpenApiDocument() {
  nlohmann::json paths = nlohmann::json::object();
  const nlohmann::json problem = {
      {"description", "An error (RFC 9457); `type` is stable per kind"},
      {"content",
       {{"application/problem+json", {{"schema", {{"$ref", "#/components/schemas/Problem"}}}}}}}};
  for (const Operation& op : Operations()) {
    nlohmann::json o = {
        {"summary", op.summary},
        {"parameters", ParametersOf(op.path)},
        {"responses",
         {{std::to_string(op.success), {{"description", "success"}}}, {"default", problem}}}};
    const std::string path = op.path;
    const bool open = path == "/healthz" || path == "/openapi.json" || path == "/";
    if (!open) o["security"] = {{{"bearer", nlohmann::json::array()}}};
    if (op.body && std::string(op.body) == "json") {
      o["requestBody"] = {{"content", {{"application/json", {{"schema", {{"type", "object"}}}}}}}};
    } else if (op.body) {
      o["requestBody"] = {{"required", true},
                          {"content",
                           {{"application/octet-stream",
                             {{"schema", {{"type", "string"}, {"format", "binary"}}}}}}}};
    }
    paths[op.path][op.method] = o;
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

void AddDocumentRoutes(Router& router) {
  constexpr RouteOptions kPublic{.authenticated = false};
  router.Add(
      "GET", "/openapi.json",
      [](const Request&, const PathParams&) { return Response::Json(200, OpenApiDocument()); },
      kPublic);
  router.Add(
      "GET", "/",
      [](const Request&, const PathParams&) {
        Response r;
        r.content_type = "text/html; charset=utf-8";
        r.body = std::string(WebFormHtml());
        return r;
      },
      kPublic);
}

}  // namespace handkin::api
