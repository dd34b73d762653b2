#include "api/v1_routes.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <type_traits>
#include <vector>

#include "api/multipart.h"
#include "api/requests.h"
#include "core/export/report.h"
#include "core/export/report_html.h"
#include "core/io/model_json.h"
#include "core/mocap/comparison.h"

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

StatusOr<nlohmann::json> JsonBody(const Request& r) {
  return ParseJsonBody(r.body);
}

// page_size (default `fallback`, 1 to `max`) and page_token from the query.
StatusOr<Page> PageOf(const Request& r, int fallback = 50, int max = 500) {
  Page p;
  p.size = fallback;
  if (auto it = r.query.find("page_size"); it != r.query.end()) {
    HANDKIN_ASSIGN_OR_RETURN(const int64_t n, IntegerParam("page_size", it->second, 1, max));
    p.size = static_cast<int>(n);
  }
  if (auto it = r.query.find("page_token"); it != r.query.end()) p.token = it->second;
  return p;
}

// A client may say what it sent (?sha256= or X-Content-SHA256): a body damaged on the way is
// refused, not stored.
Status CheckClaimedChecksum(const Request& r) {
  std::optional<std::string> claimed = r.Header("x-content-sha256");
  if (auto it = r.query.find("sha256"); it != r.query.end()) claimed = it->second;
  if (!claimed || *claimed == r.body_sha256) return Status::Ok();
  std::error_code ec;
  std::filesystem::remove(r.body_file, ec);
  return InvalidArgumentError(
      "upload-checksum-mismatch",
      fmt::format("the body's SHA-256 is {}, not {}", r.body_sha256, *claimed));
}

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

// A handler that needs a principal: authenticates, then maps the handler's Status to
// problem+json.
using Authed =
    std::function<StatusOr<Response>(const Request&, const PathParams&, const Principal&)>;

Handler WithAuth(Backend& backend, Authed f) {
  return [&backend, f = std::move(f)](const Request& r, const PathParams& p) {
    // The server authenticated the headers before reading the body (Router::Check).
    auto who = r.principal ? StatusOr<Principal>(*r.principal) : Authenticate(r, backend);
    if (!who.ok()) {
      Response res = Response::Problem(who.status(), r.path);
      res.headers.emplace_back("WWW-Authenticate", "Bearer");
      return res;
    }
    StatusOr<Response> res = f(r, p, *who);
    if (!res.ok()) return Response::Problem(res.status(), r.path);
    return *std::move(res);
  };
}

Response Created(const nlohmann::json& body, const std::string& location) {
  Response r = Response::Json(201, body);
  r.headers.emplace_back("Location", location);
  return r;
}

Response Accepted(const nlohmann::json& job) {
  Response r = Response::Json(202, job);
  r.headers.emplace_back("Location", "/v1/jobs/" + job.value("id", std::string()));
  return r;
}

}  // namespace

void AddV1Routes(Router& router, Backend& b) {
  router.SetAuthenticator([&b](const Request& r) { return Authenticate(r, b); });
  // Slow handlers run off the I/O threads; uploads are also streamed to disk first.
  constexpr RouteOptions kUpload{.upload = true, .offload = true};
  constexpr RouteOptions kSlow{.offload = true};
  router.Add("GET", "/healthz",
             [](const Request&, const PathParams&) {
               return Response::Json(200, {{"status", "ok"}});
             },
             {.authenticated = false});

  router.Add(
      "POST", "/v1/hands",
      WithAuth(
          b, [&b](const Request& r, const PathParams&, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(r));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json hand, b.CreateHand(who, body));
            return Created(hand, "/v1/hands/" + hand["id"].get<std::string>());
          }));
  router.Add(
      "GET", "/v1/hands",
      WithAuth(
          b, [&b](const Request& r, const PathParams&, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(r));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json hands, b.ListHands(who, page));
            return Response::Json(200, hands);
          }));
  router.Add(
      "GET", "/v1/hands/{hand}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json hand, b.GetHand(who, p.at("hand")));
            return Response::Json(200, hand);
          }));
  router.Add(
      "DELETE", "/v1/hands/{hand}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_RETURN_IF_ERROR(b.DeleteHand(who, p.at("hand")));
            Response r;
            r.status = 204;
            return r;
          }));

  for (const char* kind : {"labels", "image"}) {
    router.Add("PUT", fmt::format("/v1/hands/{{hand}}/postures/{{posture}}/{}", kind),
               WithAuth(b,
                        [&b, kind = std::string(kind)](const Request& r, const PathParams& p,
                                                       const Principal& who) -> StatusOr<Response> {
                          std::optional<std::string> labels;
                          if (auto it = r.query.find("labels"); it != r.query.end())
                            labels = it->second;
                          HANDKIN_RETURN_IF_ERROR(CheckClaimedChecksum(r));
                          HANDKIN_ASSIGN_OR_RETURN(
                              const nlohmann::json posture,
                              b.PutPostureFile(who, p.at("hand"), p.at("posture"), kind,
                                               {r.body_file, r.body_size, r.body_sha256}, labels));
                          return Response::Json(200, posture);
                        }),
               kUpload);
  }
  router.Add(
      "PUT", "/v1/hands/{hand}/mocap",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_RETURN_IF_ERROR(CheckClaimedChecksum(r));
            // A refused upload's file is removed by the HTTP layer.
            nlohmann::json params = nlohmann::json::object();
            HANDKIN_ASSIGN_OR_RETURN(const SegmentPoseOptions options, MocapOptions(r, &params));
            HANDKIN_ASSIGN_OR_RETURN(
                const nlohmann::json mocap,
                b.PutMocap(who, p.at("hand"), {r.body_file, r.body_size, r.body_sha256}, options,
                           params));
            return Response::Json(200, mocap);
          }),
      kUpload);
  router.Add(
      "GET", "/v1/hands/{hand}/mocap",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json mocap, b.GetMocap(who, p.at("hand")));
            return Response::Json(200, mocap);
          }));

  // The web form's uploads: the same files as the PUTs, in one multipart/form-data body with
  // a "posture" field and "labels" and/or "image" files (and "labels_mapping").
  router.Add(
      "POST", "/v1/hands/{hand}/postures",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const std::string boundary,
                                     MultipartBoundary(r.Header("content-type").value_or("")));
            const std::string dir = std::filesystem::path(r.body_file).parent_path().string();
            HANDKIN_ASSIGN_OR_RETURN(const std::vector<FormPart> parts,
                                     SplitMultipart(r.body_file, boundary, dir));
            struct Cleanup {
              const std::vector<FormPart>& parts;
              ~Cleanup() {
                std::error_code ec;
                for (const FormPart& f : parts)
                  if (!f.path.empty()) std::filesystem::remove(f.path, ec);
              }
            } cleanup{parts};
            std::string posture;
            std::optional<std::string> mapping;
            for (const FormPart& f : parts) {
              if (f.name == "posture") posture = f.value;
              if (f.name == "labels_mapping" && !f.value.empty()) mapping = f.value;
            }
            if (posture.empty()) {
              return InvalidArgumentError("multipart-invalid", "the form needs a posture field");
            }
            std::vector<PostureUpload> files;
            for (const FormPart& f : parts) {
              if ((f.name == "labels" || f.name == "image") && !f.path.empty())
                files.push_back({f.name, {f.path, f.size, ""}});
            }
            if (files.empty()) {
              return InvalidArgumentError("multipart-invalid",
                                          "the form needs a labels or an image file");
            }
            // Labels and image stored together or not at all.
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json result,
                                     b.PutPostureFiles(who, p.at("hand"), posture, files, mapping));
            return Response::Json(200, result);
          }),
      kUpload);
  router.Add("GET", "/v1/hands/{hand}/postures",
             WithAuth(b,
                      [&b](const Request& r, const PathParams& p,
                           const Principal& who) -> StatusOr<Response> {
                        HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(r, 200, 1000));
                        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json list,
                                                 b.ListPostures(who, p.at("hand"), page));
                        return Response::Json(200, list);
                      }));
  router.Add(
      "GET", "/v1/hands/{hand}/postures/{posture}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json posture,
                                     b.GetPosture(who, p.at("hand"), p.at("posture")));
            return Response::Json(200, posture);
          }));

  router.Add("POST", "/v1/hands/{hand}/registrations",
             WithAuth(b,
                      [&b](const Request& r, const PathParams& p,
                           const Principal& who) -> StatusOr<Response> {
                        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(r));
                        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json job,
                                                 b.StartRegistration(who, p.at("hand"), body));
                        return Accepted(job);
                      }));
  router.Add("GET", "/v1/hands/{hand}/poses",
             WithAuth(b,
                      [&b](const Request& r, const PathParams& p,
                           const Principal& who) -> StatusOr<Response> {
                        // A hand's poses fit one page by default (60 postures x 19 bones).
                        HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(r, 2000, 5000));
                        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json poses,
                                                 b.ListPoses(who, p.at("hand"), page));
                        return Response::Json(200, poses);
                      }));
  router.Add("PUT", "/v1/hands/{hand}/poses/{posture}/{bone}",
             WithAuth(b,
                      [&b](const Request& r, const PathParams& p,
                           const Principal& who) -> StatusOr<Response> {
                        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(r));
                        HANDKIN_ASSIGN_OR_RETURN(
                            const nlohmann::json pose,
                            b.ReviewPose(who, p.at("hand"), p.at("posture"), p.at("bone"), body));
                        return Response::Json(200, pose);
                      }));
  router.Add(
      "POST", "/v1/hands/{hand}/models",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(r));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json job, b.StartFit(who, p.at("hand"), body));
            return Accepted(job);
          }));
  router.Add(
      "GET", "/v1/models/{model}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json model, b.GetModel(who, p.at("model")));
            return Response::Json(200, model);
          }));
  router.Add(
      "POST", "/v1/models/{model}/pose",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(r));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json model, b.GetModel(who, p.at("model")));
            HANDKIN_ASSIGN_OR_RETURN(const ModelKinematics k, ModelKinematicsFromJson(model));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json poses, ModelPoseJson(k, body));
            return Response::Json(200, poses);
          }));
  router.Add(
      "GET", "/v1/models/{model}/osim",
      WithAuth(
          b,
          [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const std::string file, b.OsimBundleFile(who, p.at("model")));
            Response out;
            out.content_type = "application/zip";
            out.headers.push_back(
                {"Content-Disposition",
                 fmt::format("attachment; filename=\"handkin_{}.osim.zip\"", p.at("model"))});
            out.body_file = file;
            return out;
          }),
      kSlow);
  router.Add(
      "GET", "/v1/models/{model}/report",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            const std::string format = r.query.count("format") ? r.query.at("format") : "json";
            if (format != "json" && format != "csv" && format != "html") {
              return InvalidArgumentError("query-invalid",
                                          fmt::format("format '{}': json, csv or html", format));
            }
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json model, b.GetModel(who, p.at("model")));
            HANDKIN_ASSIGN_OR_RETURN(
                const nlohmann::json poses,
                b.ListPoses(who, model.value("hand", ""), Page{.size = 100000, .token = ""}));
            HANDKIN_ASSIGN_OR_RETURN(nlohmann::json report, ReportJson(model, poses));
            if (const auto it = r.query.find("mocap"); it != r.query.end()) {
              HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json other, b.GetModel(who, it->second));
              HANDKIN_ASSIGN_OR_RETURN(report["comparison"], CompareModels(model, other));
            }
            if (format == "json") return Response::Json(200, report);
            Response out;
            out.content_type =
                format == "csv" ? "text/csv; charset=utf-8" : "text/html; charset=utf-8";
            out.body = format == "csv" ? ReportCsv(report) : ReportHtml(report);
            return out;
          }),
      kSlow);

  router.Add(
      "GET", "/v1/models/{model}/comparison",
      WithAuth(
          b,
          [&b](const Request& r, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            const auto mocap = r.query.find("mocap");
            if (mocap == r.query.end()) {
              return InvalidArgumentError(
                  "query-invalid", "?mocap=<model> names the model fitted to motion capture");
            }
            const std::string format = r.query.count("format") ? r.query.at("format") : "json";
            if (format != "json" && format != "html") {
              return InvalidArgumentError("query-invalid",
                                          fmt::format("format '{}': json or html", format));
            }
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json mri, b.GetModel(who, p.at("model")));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json other, b.GetModel(who, mocap->second));
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json c, CompareModels(mri, other));
            if (format == "json") return Response::Json(200, c);
            Response out;
            out.content_type = "text/html; charset=utf-8";
            out.body = ComparisonPage(c);
            return out;
          }),
      kSlow);

  router.Add(
      "GET", "/v1/jobs/{job}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json job, b.GetJob(who, p.at("job")));
            return Response::Json(200, job);
          }));
  router.Add(
      "DELETE", "/v1/jobs/{job}",
      WithAuth(
          b, [&b](const Request&, const PathParams& p, const Principal& who) -> StatusOr<Response> {
            HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json job, b.CancelJob(who, p.at("job")));
            return Response::Json(200, job);
          }));
}

}  // namespace handkin::api
