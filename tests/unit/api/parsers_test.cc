// The API's parsers of untrusted input - query strings, multipart bodies, routes - on good
// input, and on many random mutations of it (they may refuse, never crash or read past).
#include <gtest/gtest.h>

#include "api/http.h"
#include "api/multipart.h"
#include "api/router.h"
#include "core/util/random.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

TEST(Query, SplitsAndDecodes) {
  const auto q = api::ParseQuery("labels=MC1%3A1%2CPP1%3A2&page_size=20&empty=&flag&a+b=c%20d");
  EXPECT_EQ(q.at("labels"), "MC1:1,PP1:2");
  EXPECT_EQ(q.at("page_size"), "20");
  EXPECT_EQ(q.at("empty"), "");
  EXPECT_EQ(q.at("flag"), "");
  EXPECT_EQ(q.at("a b"), "c d");
  EXPECT_TRUE(api::ParseQuery("").empty());
  EXPECT_EQ(api::PercentDecode("%zz%4"), "%zz%4");  // malformed escapes stay as they are
}

TEST(Router, MatchesParametersAndExplainsMisses) {
  api::Router router;
  router.Add(
      "GET", "/v1/hands/{hand}/postures/{posture}",
      [](const api::Request&, const api::PathParams& p) {
        return api::Response::Json(200, {{"hand", p.at("hand")}, {"posture", p.at("posture")}});
      });
  router.Add(
      "PUT", "/v1/hands/{hand}/postures/{posture}/labels",
      [](const api::Request&, const api::PathParams&) { return api::Response::Json(200, {}); },
      {.upload = true});
  api::Request r;
  r.method = "GET";
  r.path = "/v1/hands/h%201/postures/p01";
  const api::Response ok = router.Route(r);
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(nlohmann::json::parse(ok.body)["hand"], "h 1");
  r.method = "DELETE";
  const api::Response wrong_method = router.Route(r);
  EXPECT_EQ(wrong_method.status, 405);
  EXPECT_EQ(wrong_method.headers.at(0).first, "Allow");
  // The title says what the status says, not the Status code it was made from.
  EXPECT_EQ(nlohmann::json::parse(wrong_method.body)["title"], "method_not_allowed");
  EXPECT_EQ(nlohmann::json::parse(wrong_method.body)["status"], 405);
  r.path = "/v1/hands//postures/p01";  // an empty parameter matches nothing
  EXPECT_EQ(router.Route(r).status, 404);
  EXPECT_TRUE(router.IsUpload("PUT", "/v1/hands/h/postures/p/labels"));
  EXPECT_FALSE(router.IsUpload("GET", "/v1/hands/h/postures/p"));
}

std::string Form(const std::string& boundary) {
  return "--" + boundary + "\r\nContent-Disposition: form-data; name=\"posture\"\r\n\r\np07\r\n--" +
         boundary +
         "\r\nContent-Disposition: form-data; name=\"labels\"; filename=\"p07_labels.nii\"\r\n"
         "Content-Type: application/octet-stream\r\n\r\n" +
         std::string("\x00\x01\r\n--not-the-boundary\r\n\xff", 26) + "\r\n--" + boundary + "--\r\n";
}

TEST(Multipart, SplitsFieldsAndFiles) {
  testing::TempDir dir;
  EXPECT_EQ(api::MultipartBoundary("multipart/form-data; boundary=\"abc\"").value(), "abc");
  EXPECT_EQ(api::MultipartBoundary("multipart/form-data; boundary=xyz; charset=utf-8").value(),
            "xyz");
  EXPECT_FALSE(api::MultipartBoundary("application/json").ok());
  EXPECT_FALSE(api::MultipartBoundary("multipart/form-data").ok());

  testing::WriteFile(dir.File("body"), Form("b0undary"));
  const auto parts = api::SplitMultipart(dir.File("body"), "b0undary", dir.path().string());
  ASSERT_TRUE(parts.ok()) << parts.status().ToString();
  ASSERT_EQ(parts->size(), 2u);
  EXPECT_EQ((*parts)[0].name, "posture");
  EXPECT_EQ((*parts)[0].value, "p07");
  EXPECT_EQ((*parts)[1].filename, "p07_labels.nii");
  EXPECT_EQ(testing::ReadFile((*parts)[1].path),
            std::string("\x00\x01\r\n--not-the-boundary\r\n\xff", 26));
}

TEST(Multipart, RandomMutationsAreRefusedOrSplitNeverCrash) {
  testing::TempDir dir;
  const std::string good = Form("b0undary");
  Rng rng(17);
  int refused = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string body = good;
    const int edits = 1 + static_cast<int>(rng.Uniform(0, 4));
    for (int e = 0; e < edits && !body.empty(); ++e) {
      const size_t at = static_cast<size_t>(rng.Uniform(0, static_cast<double>(body.size())));
      switch (static_cast<int>(rng.Uniform(0, 3))) {
        case 0: body[at] = static_cast<char>(rng.Uniform(0, 256)); break;
        case 1: body.erase(at, static_cast<size_t>(rng.Uniform(1, 20))); break;
        default: body = body.substr(0, at); break;
      }
    }
    testing::WriteFile(dir.File("body"), body);
    const auto parts = api::SplitMultipart(dir.File("body"), "b0undary", dir.path().string());
    if (!parts.ok()) {
      EXPECT_EQ(parts.status().reason(), "multipart-invalid");
      ++refused;
      continue;
    }
    for (const api::FormPart& p : *parts) {
      if (!p.path.empty()) std::filesystem::remove(p.path);
    }
  }
  EXPECT_GT(refused, 100);  // the mutations did break things
}

}  // namespace
}  // namespace handkin
