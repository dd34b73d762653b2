// /v1/models/{model}/report and /comparison: the backend computes the records; here they are
// only rendered in the format asked for (JSON, CSV, one self-contained HTML page).
#include <fmt/format.h>

#include <algorithm>
#include <initializer_list>

#include "api/json/report_json.h"
#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"
#include "core/export/report.h"
#include "core/export/report_html.h"
#include "core/mocap/comparison.h"

namespace handkin::api {
namespace {

// ?format=, one of `allowed` (the first is the default).
StatusOr<std::string> FormatOf(const Request& r, std::initializer_list<const char*> allowed) {
  const std::string format = QueryParam(r, "format").value_or(*allowed.begin());
  if (std::find(allowed.begin(), allowed.end(), format) != allowed.end()) return format;
  std::string names;
  for (const char* a : allowed) names += (names.empty() ? "" : ", ") + std::string(a);
  return InvalidArgumentError("query-invalid", fmt::format("format '{}': {}", format, names));
}

Response Rendered(std::string content_type, std::string body) {
  Response out;
  out.content_type = std::move(content_type);
  out.body = std::move(body);
  return out;
}

}  // namespace

void AppendReportRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}/report",
      .summary = "Discrepancy report, ?format=json|csv|html (one self-contained page with SVG "
                 "plots); ?mocap=<model> adds the MRI-versus-MoCap comparison",
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const std::string format,
                                 FormatOf(c.request, {"json", "csv", "html"}));
        HANDKIN_ASSIGN_OR_RETURN(
            Report report, b.GetReport(c.who(), c.Param("model"), QueryParam(c.request, "mocap")));
        if (format == "json") return Response::Json(200, ReportJson(report));
        if (format == "csv") return Rendered("text/csv; charset=utf-8", ReportCsv(report));
        // The page with the hand's picture when there is one to draw; without, when not.
        if (StatusOr<std::string> figure = b.ReportFigure(c.who(), c.Param("model")); figure.ok())
          report.figure_svg = std::move(*figure);
        return Rendered("text/html; charset=utf-8", ReportHtml(report));
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}/comparison",
      .summary = "MRI versus MoCap: ?mocap=<model fitted to motion capture>, ?format=json|html; "
                 "mean residuals of single joints and whole fingers per source, n, Student's "
                 "t-test p-values",
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        const std::optional<std::string> mocap = QueryParam(c.request, "mocap");
        if (!mocap) {
          return InvalidArgumentError("query-invalid",
                                      "?mocap=<model> names the model fitted to motion capture");
        }
        HANDKIN_ASSIGN_OR_RETURN(const std::string format, FormatOf(c.request, {"json", "html"}));
        HANDKIN_ASSIGN_OR_RETURN(const Comparison comparison,
                                 b.GetComparison(c.who(), c.Param("model"), *mocap));
        if (format == "json") return Response::Json(200, ComparisonJson(comparison));
        return Rendered("text/html; charset=utf-8", ComparisonPage(comparison));
      },
  });
}

}  // namespace handkin::api
