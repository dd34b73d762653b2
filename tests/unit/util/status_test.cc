#include "core/util/status.h"

#include <gtest/gtest.h>

namespace handkin {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2) return InvalidArgumentError("odd", "odd number");
  return x / 2;
}

StatusOr<int> Quarter(int x) {
  HANDKIN_ASSIGN_OR_RETURN(int h, Half(x));
  HANDKIN_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

TEST(Status, CarriesCodeReasonAndMessage) {
  const Status s = InvalidArgumentError("volume-truncated", "file ends early");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.ToString(), "invalid_argument [volume-truncated]: file ends early");
  EXPECT_EQ(s.WithContext("p07").message(), "p07: file ends early");
  EXPECT_EQ(s.WithContext("p07").reason(), "volume-truncated");
  EXPECT_TRUE(Status::Ok().ok());
}

TEST(StatusOr, PropagatesErrorsThroughTheMacros) {
  EXPECT_EQ(*Quarter(8), 2);
  EXPECT_EQ(Quarter(6).status().reason(), "odd");
  EXPECT_EQ(Quarter(5).status().reason(), "odd");
}

}  // namespace
}  // namespace handkin
