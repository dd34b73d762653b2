#include "api/problem.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace handkin {
namespace {

TEST(Problem, MapsStatusToProblemJsonWithAStableType) {
  const auto j = api::ProblemJson(InvalidArgumentError("labels-missing", "no PD5"), "/v1/x");
  EXPECT_EQ(j["type"], "https://handkin.dev/problems/labels-missing");
  EXPECT_EQ(j["status"], 400);
  EXPECT_EQ(j["detail"], "no PD5");
  EXPECT_EQ(j["instance"], "/v1/x");
  EXPECT_EQ(api::HttpStatusOf(StatusCode::kNotFound), 404);
  EXPECT_EQ(api::HttpStatusOf(StatusCode::kResourceExhausted), 413);
}

}  // namespace
}  // namespace handkin
