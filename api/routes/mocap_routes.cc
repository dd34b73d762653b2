// /v1/hands/{hand}/mocap: a motion capture recording (TRC or CSV) and the segment poses
// computed from it at once.
#include <fmt/format.h>

#include <cmath>
#include <type_traits>
#include <vector>

#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"
#include "core/mocap/segment_poses.h"

namespace handkin::api {
namespace {

// Frame numbers and times (s) in a recording's query: |value| at most this.
constexpr double kMaxFrameOrTime = 1e9;

// "2,3,7" or "0.5,1.25": a list of numbers from the query.
template <typename T>
StatusOr<std::vector<T>> NumberList(const std::string& key, const std::string& text) {
  std::vector<T> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? comma : comma - start);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    // Frame numbers and times are bounded so that the conversion below is defined.
    if (item.empty() || *end != '\0' || !std::isfinite(v) || std::abs(v) > kMaxFrameOrTime ||
        (std::is_integral_v<T> && v != std::floor(v))) {
      return InvalidArgumentError(
          "query-invalid",
          fmt::format("{}: '{}' is not a {} (at most 1e9)", key, item.substr(0, 64),
                      std::is_integral_v<T> ? "frame number" : "time"));
    }
    out.push_back(static_cast<T>(v));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// PUT .../mocap's query: reference_frame | reference_time, frames | times, markers.
StatusOr<SegmentPoseOptions> MocapOptions(const Request& r, nlohmann::json* params) {
  SegmentPoseOptions o;
  const auto get = [&](const char* key) -> const std::string* {
    const auto it = r.query.find(key);
    return it == r.query.end() ? nullptr : &it->second;
  };
  if (get("reference_frame") && get("reference_time"))
    return InvalidArgumentError("query-invalid", "give reference_frame or reference_time");
  if (get("frames") && get("times"))
    return InvalidArgumentError("query-invalid", "give frames or times");
  if (const std::string* v = get("reference_frame")) {
    HANDKIN_ASSIGN_OR_RETURN(const auto f, NumberList<int64_t>("reference_frame", *v));
    if (f.size() != 1) return InvalidArgumentError("query-invalid", "one reference_frame");
    o.reference.frame = f[0];
    (*params)["reference_frame"] = f[0];
  }
  if (const std::string* v = get("reference_time")) {
    HANDKIN_ASSIGN_OR_RETURN(const auto t, NumberList<double>("reference_time", *v));
    if (t.size() != 1) return InvalidArgumentError("query-invalid", "one reference_time");
    o.reference.time = t[0];
    (*params)["reference_time"] = t[0];
  }
  if (const std::string* v = get("frames")) {
    HANDKIN_ASSIGN_OR_RETURN(const auto frames, NumberList<int64_t>("frames", *v));
    for (int64_t f : frames) o.postures.push_back({.frame = f, .time = std::nullopt});
    (*params)["frames"] = frames;
  }
  if (const std::string* v = get("times")) {
    HANDKIN_ASSIGN_OR_RETURN(const auto times, NumberList<double>("times", *v));
    for (double t : times) o.postures.push_back({.frame = std::nullopt, .time = t});
    (*params)["times"] = times;
  }
  if (const std::string* v = get("markers")) {
    HANDKIN_ASSIGN_OR_RETURN(o.markers, MarkerSet::Parse(*v));
    (*params)["markers"] = *v;
  }
  return o;
}

}  // namespace

void AppendMocapRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/mocap",
      .summary = "Upload a motion capture recording (TRC, or CSV Frame,Time,M_X,M_Y,M_Z,...); "
                 "query reference_frame|reference_time, frames=2,3,...|times=... (each within "
                 "1e9), markers=PP2=a,b,c;PALM=...; answers with the segments and postures found",
      .body = BodyKind::kFile,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Upload upload, CheckedUpload(c.request));
        // A refused upload's file is removed by the HTTP layer.
        nlohmann::json params = nlohmann::json::object();
        HANDKIN_ASSIGN_OR_RETURN(const SegmentPoseOptions options,
                                 MocapOptions(c.request, &params));
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json mocap,
                                 b.PutMocap(c.who(), c.Param("hand"), upload, options, params));
        return Response::Json(200, mocap);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}/mocap",
      .summary = "The recording's segments, postures and segment poses",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json mocap, b.GetMocap(c.who(), c.Param("hand")));
        return Response::Json(200, mocap);
      },
  });
}

}  // namespace handkin::api
