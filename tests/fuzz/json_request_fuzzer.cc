// JSON request bodies as the API's handlers take them: ParseJsonBody (an object, at most
// kMaxJsonDepth deep, never throws), then the validators of POST .../registrations
// (RegistrationParams), POST .../models (FitOptionsFromJson), POST /v1/hands (NewHandFromJson)
// and PUT .../label-mapping (LabelMappingFromJson, then LabelSpec::Parse), and every result or
// refusal dumped as the service would send it. Each accepted value is within its documented range;
// a fit request's normalized form reads back to itself; every refusal is a 4xx problem that
// can be encoded (invalid UTF-8 in a client's string must not reach a dump).
#include <cstdint>
#include <string>
#include <string_view>

#include "api/json/record_json.h"
#include "api/requests.h"
#include "core/hand/label_mapping.h"
#include "core/io/json_parse.h"
#include "core/io/model_json.h"
#include "tests/fuzz/fuzz_checks.h"

namespace {

using handkin::fuzz::Check;

// The nesting of a parsed document, counted up to `stop` (the recursion is bounded by it).
int Depth(const nlohmann::json& j, int stop) {
  if (!j.is_structured() || stop <= 0) return 0;
  int deepest = 0;
  for (const auto& child : j) deepest = std::max(deepest, Depth(child, stop - 1));
  return 1 + deepest;
}

void CheckDump(const nlohmann::json& j, std::string_view what) {
  const std::string text = handkin::DumpJson(j);
  Check(handkin::IsValidUtf8(text), "DumpJson gives valid UTF-8", what);
  // What is sent reads back (DumpJson replaced any invalid UTF-8).
  const auto back = handkin::ParseJson(text);
  Check(back.ok(), "a dumped document parses again", what);
  Check(handkin::DumpJson(*back) == text, "a dumped document dumps the same again", what);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = handkin::fuzz::AsText(data, size);
  const handkin::StatusOr<nlohmann::json> body = handkin::api::ParseJsonBody(text);
  if (!body.ok()) {
    handkin::fuzz::CheckRefusal(body.status(), "ParseJsonBody");
    return 0;
  }
  Check(body->is_object(), "a request body is an object");
  Check(Depth(*body, handkin::kMaxJsonDepth + 2) <= handkin::kMaxJsonDepth,
        "an accepted body is at most kMaxJsonDepth deep");
  CheckDump(*body, "the body");

  const handkin::StatusOr<nlohmann::json> registration = handkin::api::RegistrationParams(*body);
  if (registration.ok()) {
    const nlohmann::json& p = *registration;
    Check(p.is_object(), "registration params are an object");
    if (p.contains("repeats")) {
      Check(p["repeats"].is_number_integer() && p["repeats"].get<int64_t>() >= 1 &&
                p["repeats"].get<int64_t>() <= handkin::api::kMaxRepeats,
            "repeats within 1..kMaxRepeats");
    }
    if (p.contains("seed")) {
      Check(p["seed"].is_number_integer() && p["seed"].get<int64_t>() >= 0 &&
                p["seed"].get<int64_t>() <= handkin::api::kMaxSeed,
            "seed within 0..kMaxSeed");
    }
    CheckDump(p, "registration params");
    handkin::fuzz::Say("RegistrationParams", handkin::DumpJson(p));
  } else {
    handkin::fuzz::CheckRefusal(registration.status(), "RegistrationParams");
  }

  nlohmann::json normalized;
  const auto fit = handkin::FitOptionsFromJson(*body, &normalized);
  if (fit.ok()) {
    CheckDump(normalized, "normalized fit options");
    // "`normalized` ... which this function reads back to the same options."
    nlohmann::json again;
    const auto reread = handkin::FitOptionsFromJson(normalized, &again);
    Check(reread.ok(), "normalized fit options are accepted again");
    Check(again == normalized, "normalized fit options normalize to themselves");
    handkin::fuzz::Say("FitOptionsFromJson", handkin::DumpJson(normalized));
  } else {
    handkin::fuzz::CheckRefusal(fit.status(), "FitOptionsFromJson");
  }

  const auto hand = handkin::NewHandFromJson(*body);
  if (hand.ok()) {
    Check(!hand->name.empty() && hand->name.size() <= 200, "a hand's name has 1-200 bytes");
    Check(hand->description.size() <= 10000, "a description has at most 10,000 bytes");
  } else {
    handkin::fuzz::CheckRefusal(hand.status(), "NewHandFromJson");
  }
  const auto mapping = handkin::LabelMappingFromJson(*body);
  if (!mapping.ok()) {
    handkin::fuzz::CheckRefusal(mapping.status(), "LabelMappingFromJson");
  } else if (*mapping) {
    Check((*mapping)->size() <= handkin::kMaxLabelMappingBytes,
          "a label mapping has at most 64 KiB");
    const auto spec = handkin::LabelSpec::Parse(**mapping);
    if (spec.ok()) {
      // What the hand stores is the written-back form; it must read as the same.
      const auto back = handkin::LabelSpec::Parse(spec->ToString());
      Check(back.ok() && back->ToString() == spec->ToString(), "a stored mapping reads back");
    } else {
      handkin::fuzz::CheckRefusal(spec.status(), "LabelSpec::Parse");
    }
  }
  return 0;
}
