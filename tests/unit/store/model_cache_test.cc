// Stored models are decoded once and kept; a row written again is decoded afresh, a document
// of another shape is refused and not kept, and the cache holds no more than it is asked to.
#include "server/service/model_cache.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace handkin {
namespace {

ModelRow Row(const std::string& id, double created_at, const std::string& hand) {
  const nlohmann::json doc = {{"id", id}, {"hand", hand}, {"joints", nlohmann::json::array()}};
  return {.id = id, .hand_id = hand, .document = doc.dump(), .created_at = created_at};
}

TEST(ModelCache, ARowIsDecodedOnceAndARowWrittenAgainAfresh) {
  ModelCache cache;
  const auto first = cache.Decode(Row("m1", 1.0, "h1")).value();
  EXPECT_EQ(first->hand, "h1");
  // The same row: the same decoded model, not a second decoding.
  EXPECT_EQ(cache.Decode(Row("m1", 1.0, "h1")).value().get(), first.get());
  // The fit job ran again and wrote its row again: the same id and creation time
  // (ModelStore::Put keeps them), another document.
  const auto again = cache.Decode(Row("m1", 1.0, "h2")).value();
  EXPECT_NE(again.get(), first.get());
  EXPECT_EQ(again->hand, "h2");
}

TEST(ModelCache, ADocumentOfAnotherShapeIsRefusedEveryTime) {
  ModelCache cache;
  ModelRow bad = Row("m1", 1.0, "h1");
  bad.document = R"({"joints": 3})";
  EXPECT_EQ(cache.Decode(bad).status().reason(), "model-invalid");
  EXPECT_EQ(cache.Decode(bad).status().reason(), "model-invalid");
  bad.document = "{not json";
  EXPECT_FALSE(cache.Decode(bad).ok());
}

TEST(ModelCache, WithNoCapacityDecodesEveryTime) {
  ModelCache cache(0);
  const auto a = cache.Decode(Row("a", 1, "h")).value();
  EXPECT_NE(cache.Decode(Row("a", 1, "h")).value().get(), a.get());
}

TEST(ModelCache, HoldsAtMostItsCapacityDroppingTheLeastRecentlyUsed) {
  ModelCache cache(2);
  const auto a = cache.Decode(Row("a", 1, "h")).value();
  const auto b = cache.Decode(Row("b", 1, "h")).value();
  EXPECT_EQ(cache.Decode(Row("a", 1, "h")).value().get(), a.get());  // a used last
  cache.Decode(Row("c", 1, "h")).value();                            // b goes
  EXPECT_EQ(cache.Decode(Row("a", 1, "h")).value().get(), a.get());
  EXPECT_NE(cache.Decode(Row("b", 1, "h")).value().get(), b.get()) << "b was dropped";
}

}  // namespace
}  // namespace handkin
