// Registration and its results: POST /v1/hands/{hand}/registrations (a job), the hand's
// poses, and a person's review of one pose.
#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"
#include "core/io/pose_json.h"

namespace handkin::api {

void AppendPoseRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "POST",
      .path = "/v1/hands/{hand}/registrations",
      .summary = "Register every posture not yet registered {reference_posture?, repeats? "
                 "(1-10000), seed? (0-2147483647)}: a job; while one is queued or running, "
                 "that job",
      .success = 202,
      .body = BodyKind::kJson,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const Job job,
                                 b.StartRegistration(c.who(), c.Param("hand"), body));
        return Accepted(job);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}/poses",
      .summary = "Every bone pose of the hand (page_size 1-5000, default 2000)",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        // A hand's poses fit one page by default (60 postures x 19 bones).
        HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(c.request, 2000, 5000));
        HANDKIN_ASSIGN_OR_RETURN(const Paged<nlohmann::json> poses,
                                 b.ListPoses(c.who(), c.Param("hand"), page));
        return Response::Json(
            200, PagedJson("poses", poses, [](const nlohmann::json& pose) { return pose; }));
      },
  });
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/poses/{posture}/{bone}",
      .summary = "Review a pose: {cluster: k} or {discard: true}",
      .body = BodyKind::kJson,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const PoseReview review, PoseReviewFromJson(body));
        HANDKIN_ASSIGN_OR_RETURN(
            const nlohmann::json pose,
            b.ReviewPose(c.who(), c.Param("hand"), c.Param("posture"), c.Param("bone"), review));
        return Response::Json(200, pose);
      },
  });
}

}  // namespace handkin::api
