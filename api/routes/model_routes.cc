// /v1/hands/{hand}/models (a fit job) and /v1/models/{model}: the fitted model, its forward
// kinematics and its OpenSim bundle.
#include <fmt/format.h>

#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"

namespace handkin::api {

void AppendModelRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "POST",
      .path = "/v1/hands/{hand}/models",
      .summary = "Fit a model {source? (mri|mocap), preset? (simple|intermediate|complex|mocap) "
                 "| rot_limit_deg, trans_limit_mm; joint_types?; bootstrap_resamples?; "
                 "outlier_test?; refine?; selection? (limits|loocv|bic)}: a job",
      .success = 202,
      .body = BodyKind::kJson,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const Job job, b.StartFit(c.who(), c.Param("hand"), body));
        return Accepted(job);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}",
      .summary = "A fitted model",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json model, b.GetModel(c.who(), c.Param("model")));
        return Response::Json(200, model);
      },
  });
  table->push_back({
      .method = "POST",
      .path = "/v1/models/{model}/pose",
      .summary = "Forward kinematics: {coordinates: {MCP2_flexion: 30, ...}} (deg) -> the pose of "
                 "every bone the model has",
      .body = BodyKind::kJson,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json poses,
                                 b.PoseModel(c.who(), c.Param("model"), body));
        return Response::Json(200, poses);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}/osim",
      .summary = "The OpenSim bundle: a zip of <name>/<name>.osim and <name>/Geometry/<BONE>.vtp",
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const std::string file,
                                 b.OsimBundleFile(c.who(), c.Param("model")));
        Response out;
        out.content_type = "application/zip";
        out.headers.push_back(
            {"Content-Disposition",
             fmt::format("attachment; filename=\"handkin_{}.osim.zip\"", c.Param("model"))});
        out.body_file = file;
        return out;
      },
  });
}

}  // namespace handkin::api
