// What the API accepts of a request before anything acts on it: JSON of bounded depth,
// parameters inside their documented ranges, paths and queries decoded as the RFCs say, and
// problems that are valid UTF-8 and tell nothing of the server's insides.
#include "api/requests.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "api/http.h"
#include "api/multipart.h"
#include "api/problem.h"
#include "api/router.h"
#include "core/io/json_parse.h"
#include "core/util/utf8.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

std::string Nested(int depth, const std::string& inner = "") {
  return std::string(static_cast<size_t>(depth), '[') + inner +
         std::string(static_cast<size_t>(depth), ']');
}

TEST(JsonBody, NestingBeyondTheLimitIsRefusedBeforeParsing) {
  EXPECT_TRUE(api::ParseJsonBody("{\"a\": " + Nested(kMaxJsonDepth - 1) + "}").ok());
  EXPECT_EQ(api::ParseJsonBody("{\"a\": " + Nested(kMaxJsonDepth) + "}").status().reason(),
            "json-too-deep");
  // What crashed the server: 100,000 levels inside an object, 500,000 at the top.
  EXPECT_EQ(
      api::ParseJsonBody("{\"joint_types\": {\"XYZ\": " + Nested(100000) + "}}").status().reason(),
      "json-too-deep");
  EXPECT_EQ(api::ParseJsonBody("{\"x\": " + Nested(500000) + "}").status().reason(),
            "json-too-deep");
  // Brackets inside strings (and escaped quotes) are text, not nesting.
  EXPECT_TRUE(api::ParseJsonBody("{\"a\": \"" + Nested(1000) + "\\\"" + Nested(10) + "\"}").ok());
}

TEST(JsonBody, OnlyObjectsAreRequestBodies) {
  EXPECT_EQ(api::ParseJsonBody("{\"a\":").status().reason(), "json-malformed");
  EXPECT_NE(api::ParseJsonBody("{\"a\":").status().message().find("at byte"), std::string::npos);
  EXPECT_EQ(api::ParseJsonBody("[1, 2]").status().reason(), "json-malformed");
  EXPECT_EQ(api::ParseJsonBody("").value(), nlohmann::json::object());
  // A number beyond double threw out of nlohmann even without exceptions.
  EXPECT_EQ(api::ParseJsonBody(R"({"x": 1e400})").status().reason(), "json-malformed");
  EXPECT_EQ(api::ParseJsonBody("{\"x\": " + std::string(100000, '9') + "}").status().reason(),
            "json-malformed");
}

TEST(RegistrationParams, RepeatsAndSeedStayInTheirRanges) {
  for (const char* bad :
       {R"({"repeats": 2147483648})", R"({"repeats": 1000000000})", R"({"repeats": 0})",
        R"({"repeats": -1})", R"({"repeats": 1.5})", R"({"repeats": "10"})", R"({"seed": -1})",
        R"({"seed": 1e300})", R"({"seed": 18446744073709551615})", R"({"reference_posture": 3})"}) {
    SCOPED_TRACE(bad);
    auto params = api::RegistrationParams(nlohmann::json::parse(bad));
    ASSERT_FALSE(params.ok());
    EXPECT_EQ(params.status().reason(), "registration-invalid");
  }
  auto ok = api::RegistrationParams(nlohmann::json::parse(R"({"repeats": 10000, "seed": 0})"));
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ((*ok)["repeats"], 10000);
  EXPECT_EQ((*ok)["seed"], 0);
}

TEST(IntegerParam, WholeNumbersInRangeOnly) {
  EXPECT_EQ(api::IntegerParam("page_size", "20", 1, 500).value(), 20);
  for (const char* bad : {"", "0", "501", "1e3", " 5", "5 ", "\xff", "99999999999999999999"}) {
    SCOPED_TRACE(bad);
    auto v = api::IntegerParam("page_size", bad, 1, 500);
    ASSERT_FALSE(v.ok());
    EXPECT_EQ(v.status().reason(), "query-invalid");
    EXPECT_TRUE(IsValidUtf8(v.status().message()));
  }
}

TEST(BooleanParam, OneOrZeroTrueOrFalseOnly) {
  EXPECT_TRUE(api::BooleanParam("propagated", "1").value());
  EXPECT_TRUE(api::BooleanParam("propagated", "true").value());
  EXPECT_FALSE(api::BooleanParam("propagated", "0").value());
  EXPECT_FALSE(api::BooleanParam("propagated", "false").value());
  for (const char* bad : {"", "yes", "TRUE", "2", " 1", "\xff"}) {
    SCOPED_TRACE(bad);
    auto v = api::BooleanParam("propagated", bad);
    ASSERT_FALSE(v.ok());
    EXPECT_EQ(v.status().reason(), "query-invalid");
    EXPECT_NE(v.status().message().find("propagated"), std::string::npos);
    EXPECT_TRUE(IsValidUtf8(v.status().message()));
  }
}

TEST(PercentDecoding, APlusIsASpaceOnlyInQueries) {
  EXPECT_EQ(api::PercentDecodePath("a+b%20c"), "a+b c");
  EXPECT_EQ(api::PercentDecode("a+b%20c"), "a b c");
  EXPECT_EQ(api::PercentDecodePath("%ff%fe"), "\xff\xfe");
  EXPECT_EQ(api::PercentDecodePath("%f"), "%f");
}

TEST(Utf8, IllFormedSequencesAreReplaced) {
  EXPECT_TRUE(IsValidUtf8("plain ascii, \xc3\xa9t\xc3\xa9, \xe2\x82\xac, \xf0\x9f\x96\x90"));
  for (const char* bad : {"\xff", "\xc0\xaf", "\xe0\x80\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80",
                          "\xe2\x82", "abc\x80"}) {
    EXPECT_FALSE(IsValidUtf8(bad));
    EXPECT_TRUE(IsValidUtf8(ValidUtf8(bad)));
    EXPECT_NE(ValidUtf8(bad).find("\xEF\xBF\xBD"), std::string::npos);
  }
  EXPECT_EQ(ValidUtf8("a\xffz"), "a\xEF\xBF\xBDz");
}

TEST(Problems, AreValidUtf8AndWithholdServerInternals) {
  const nlohmann::json client = api::ProblemJson(
      InvalidArgumentError("posture-name-invalid", "posture name '\xff\xfe'"), "/v1/hands/\xff");
  EXPECT_TRUE(IsValidUtf8(client["detail"].get<std::string>()));
  EXPECT_TRUE(IsValidUtf8(client["instance"].get<std::string>()));
  EXPECT_NO_THROW((void)client.dump());
  const nlohmann::json server = api::ProblemJson(
      Status(StatusCode::kInternal, "database-error",
             "SELECT sha256 FROM files WHERE ... : /var/lib/handkin/handkin.db is locked"));
  const std::string detail = server["detail"].get<std::string>();
  EXPECT_EQ(detail.find("SELECT"), std::string::npos) << detail;
  EXPECT_EQ(detail.find("/var/lib"), std::string::npos) << detail;
  EXPECT_NE(detail.find("incident"), std::string::npos) << detail;
  EXPECT_EQ(server["type"], std::string(api::kProblemTypeBase) + "database-error");
}

TEST(RouterCheck, RoutesAndCredentialsAreDecidedFromTheHeadersAlone) {
  api::Router router;
  int authenticated = 0;
  router.SetAuthenticator([&](const api::Request& r) -> StatusOr<api::Principal> {
    ++authenticated;
    if (r.Header("authorization") == "Bearer good") return api::Principal{"u1", "alice", false};
    return Status(StatusCode::kUnauthenticated, "token-invalid", "no");
  });
  router.Add("PUT", "/v1/hands/{hand}/postures/{posture}/labels",
             [](const api::Request& r, const api::PathParams&) {
               return api::Response::Json(200, {{"who", r.principal ? r.principal->name : ""}});
             },
             {.upload = true});
  router.Add(
      "GET", "/healthz",
      [](const api::Request&, const api::PathParams&) { return api::Response::Json(200, {}); },
      {.authenticated = false});
  api::Request head;
  head.method = "PUT";
  head.path = "/v1/hands/h/postures/p/labels";
  api::RouteCheck check = router.Check(head);
  ASSERT_TRUE(check.refusal);
  EXPECT_EQ(check.refusal->status, 401);
  head.headers["authorization"] = "Bearer good";
  check = router.Check(head);
  EXPECT_FALSE(check.refusal);
  EXPECT_TRUE(check.options.upload);
  ASSERT_TRUE(check.principal);
  EXPECT_EQ(check.principal->name, "alice");
  head.path = "/v1/nowhere";
  check = router.Check(head);
  ASSERT_TRUE(check.refusal);
  EXPECT_EQ(check.refusal->status, 404);
  head.method = "GET";
  head.path = "/healthz";
  head.headers.clear();
  const int before = authenticated;
  EXPECT_FALSE(router.Check(head).refusal);
  EXPECT_EQ(authenticated, before) << "public routes need no token";
}

TEST(Multipart, ABrokenPartLeavesNoFileOfTheEarlierOnes) {
  testing::TempDir dir;
  const std::string body =
      "--B\r\nContent-Disposition: form-data; name=\"labels\"; filename=\"l.nii\"\r\n\r\n"
      "LABELBYTES\r\n--B\r\nContent-Disposition: form-data; name=\"image\"; "
      "filename=\"i.nii\"\r\n\r\nno closing boundary";
  testing::WriteFile(dir.File("body"), body);
  const std::string out = dir.File("parts");
  std::filesystem::create_directories(out);
  const auto parts = api::SplitMultipart(dir.File("body"), "B", out);
  ASSERT_FALSE(parts.ok());
  EXPECT_EQ(parts.status().reason(), "multipart-invalid");
  EXPECT_TRUE(std::filesystem::is_empty(out)) << "the labels part's file was left behind";
}

}  // namespace
}  // namespace handkin
