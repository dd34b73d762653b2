// The route table is the API: what the router serves and what /openapi.json describes are
// the same list, and nothing is served without being described.
#include "api/routes/route_table.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "api/openapi.h"

namespace handkin {
namespace {

// A backend that knows one token and nothing else: every call after authentication is
// kNotFound, so a routed request shows up as a problem+json 404 "fake-backend".
class FakeBackend final : public api::Backend {
 public:
  StatusOr<api::Principal> Authenticate(const std::string& token) override {
    if (token == "good") return api::Principal{"u1", "alice", false};
    return Status(StatusCode::kUnauthenticated, "token-invalid", "unknown token");
  }
#define HANDKIN_NOT_FOUND(...)                        \
  override {                                          \
    return NotFoundError("fake-backend", "not here"); \
  }
  StatusOr<Hand> CreateHand(const api::Principal&, const NewHand&) HANDKIN_NOT_FOUND();
  StatusOr<api::Paged<Hand>> ListHands(const api::Principal&, const api::Page&) HANDKIN_NOT_FOUND();
  StatusOr<Hand> GetHand(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  Status DeleteHand(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  StatusOr<Posture> PutPostureFile(const api::Principal&, const std::string&, const std::string&,
                                   const std::string&, const api::Upload&,
                                   const std::optional<std::string>&) HANDKIN_NOT_FOUND();
  StatusOr<Posture> PutPostureFiles(const api::Principal&, const std::string&, const std::string&,
                                    const std::vector<api::PostureUpload>&,
                                    const std::optional<std::string>&) HANDKIN_NOT_FOUND();
  StatusOr<api::Paged<Posture>> ListPostures(const api::Principal&, const std::string&,
                                             const api::Page&) HANDKIN_NOT_FOUND();
  StatusOr<Posture> GetPosture(const api::Principal&, const std::string&, const std::string&)
      HANDKIN_NOT_FOUND();
  StatusOr<Job> StartRegistration(const api::Principal&, const std::string&, const nlohmann::json&)
      HANDKIN_NOT_FOUND();
  StatusOr<api::Paged<nlohmann::json>> ListPoses(const api::Principal&, const std::string&,
                                                 const api::Page&) HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> ReviewPose(const api::Principal&, const std::string&, const std::string&,
                                      const std::string&, const PoseReview&) HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> SetLabelTable(const api::Principal&, const std::string&,
                                         const std::optional<api::Upload>&) HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> SetLabelMapping(const api::Principal&, const std::string&,
                                           const std::optional<std::string>&) HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> PutMocap(const api::Principal&, const std::string&, const api::Upload&,
                                    const SegmentPoseOptions&, const nlohmann::json&)
      HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> GetMocap(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  StatusOr<Job> StartFit(const api::Principal&, const std::string&, const nlohmann::json&)
      HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> GetModel(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  StatusOr<nlohmann::json> PoseModel(const api::Principal&, const std::string&,
                                     const nlohmann::json&) HANDKIN_NOT_FOUND();
  StatusOr<Report> GetReport(const api::Principal&, const std::string&,
                             const std::optional<std::string>&) HANDKIN_NOT_FOUND();
  StatusOr<Comparison> GetComparison(const api::Principal&, const std::string&, const std::string&)
      HANDKIN_NOT_FOUND();
  StatusOr<std::string> OsimBundleFile(const api::Principal&, const std::string&)
      HANDKIN_NOT_FOUND();
  StatusOr<std::string> ModelMeshesFile(const api::Principal&, const std::string&)
      HANDKIN_NOT_FOUND();
  StatusOr<std::string> ReportFigure(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  StatusOr<std::string> PostureLabelsFile(const api::Principal&, const std::string&,
                                          const std::string&, bool) HANDKIN_NOT_FOUND();
  StatusOr<Job> GetJob(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
  StatusOr<Job> CancelJob(const api::Principal&, const std::string&) HANDKIN_NOT_FOUND();
#undef HANDKIN_NOT_FOUND
};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// A concrete path for a pattern: every {parameter} becomes "x1".
std::string Concrete(const std::string& pattern) {
  return std::regex_replace(pattern, std::regex(R"(\{[a-z_]+\})"), "x1");
}

class RouteTableTest : public testing::Test {
 protected:
  RouteTableTest() : table_(api::V1RouteTable(backend_)) {
    api::AddRoutes(table_, backend_, router_);
  }
  FakeBackend backend_;
  api::RouteTable table_;
  api::Router router_;
};

TEST_F(RouteTableTest, EveryRouteIsDescribedAndEveryDescriptionIsARoute) {
  const nlohmann::json doc = api::OpenApiDocument(table_);
  std::set<std::pair<std::string, std::string>> described, routed;
  for (const auto& [path, methods] : doc["paths"].items()) {
    for (const auto& [method, op] : methods.items()) {
      described.insert({Upper(method), path});
      EXPECT_FALSE(op["summary"].get<std::string>().empty()) << method << " " << path;
    }
  }
  for (const api::RouteEntry& e : table_) {
    EXPECT_TRUE(routed.insert({e.method, e.path}).second) << "twice: " << e.method << " " << e.path;
    EXPECT_EQ(e.method, Upper(e.method));
    EXPECT_TRUE(e.handler) << e.path;
  }
  EXPECT_EQ(described, routed);
}

TEST_F(RouteTableTest, EveryDescribedPathAnswersWithItsOwnHandler) {
  const nlohmann::json doc = api::OpenApiDocument(table_);
  for (const auto& [path, methods] : doc["paths"].items()) {
    for (const auto& [method, op] : methods.items()) {
      api::Request r;
      r.method = Upper(method);
      r.path = Concrete(path);
      const bool secured = op.contains("security");
      // Without a token: a secured route refuses with 401 before any body is read; a public
      // one is let through. Never "no such route".
      const api::RouteCheck head = router_.Check(r);
      if (secured) {
        ASSERT_TRUE(head.refusal) << r.method << " " << r.path;
        EXPECT_EQ(head.refusal->status, 401) << r.method << " " << r.path;
      } else {
        EXPECT_FALSE(head.refusal) << r.method << " " << r.path;
      }
      r.headers["authorization"] = "Bearer good";
      const api::RouteCheck authed = router_.Check(r);
      EXPECT_FALSE(authed.refusal) << r.method << " " << r.path;
      EXPECT_EQ(
          authed.options.upload,
          op.contains("requestBody") && !op["requestBody"]["content"].contains("application/json"))
          << r.method << " " << r.path;
      // The handler runs: a secured route reaches the backend (its 404), or refuses the
      // request it was given (400: no body, no query) - never the router's 404/405.
      r.principal = authed.principal;
      const api::Response res = router_.Route(r);
      EXPECT_NE(res.status, 405) << r.method << " " << r.path;
      // (The viewer's files are the route's own: a made-up name is its 404.)
      if (res.status == 404 && r.path.rfind("/v1/viewer/", 0) != 0) {
        EXPECT_NE(res.body.find("fake-backend"), std::string::npos)
            << r.method << " " << r.path << ": " << res.body;
      }
    }
  }
}

TEST_F(RouteTableTest, OpenApiJsonServesTheDocumentOfTheWholeTable) {
  api::Request r;
  r.method = "GET";
  r.path = "/openapi.json";
  const api::Response res = router_.Route(r);
  ASSERT_EQ(res.status, 200);
  const nlohmann::json served = nlohmann::json::parse(res.body);
  EXPECT_EQ(served, api::OpenApiDocument(table_));
  EXPECT_EQ(served["paths"].size(), 25u) << served["paths"].dump(1);
  EXPECT_TRUE(
      served["paths"]["/v1/hands/{hand}/postures"]["post"]["requestBody"]["content"].contains(
          "multipart/form-data"));
}

TEST_F(RouteTableTest, AHandlersStatusBecomesProblemJson) {
  api::Request r;
  r.method = "GET";
  r.path = "/v1/models/m1/report";
  r.query["format"] = "pdf";
  r.principal = api::Principal{"u1", "alice", false};
  const api::Response res = router_.Route(r);
  EXPECT_EQ(res.status, 400);
  EXPECT_EQ(res.content_type, "application/problem+json");
  EXPECT_NE(res.body.find("query-invalid"), std::string::npos) << res.body;
}

}  // namespace
}  // namespace handkin
