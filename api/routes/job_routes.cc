// /v1/jobs/{job}: what a script polls (state, progress, result or error) and cancels.
#include "api/json/record_json.h"
#include "api/routes/route_table.h"

namespace handkin::api {

void AppendJobRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "GET",
      .path = "/v1/jobs/{job}",
      .summary = "A job: state, progress, result or error",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Job job, b.GetJob(c.who(), c.Param("job")));
        return Response::Json(200, JobJson(job));
      },
  });
  table->push_back({
      .method = "DELETE",
      .path = "/v1/jobs/{job}",
      .summary = "Cancel a job",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Job job, b.CancelJob(c.who(), c.Param("job")));
        return Response::Json(200, JobJson(job));
      },
  });
}

}  // namespace handkin::api
