// Query strings and path segments as a request line carries them: ParseQuery, PercentDecode
// (a query component: '+' a space), PercentDecodePath (RFC 3986: '+' a plus), the integer
// parameters (IntegerParam, with the API's ranges), the yes/no ones (BooleanParam) and the
// UTF-8 repair that everything echoed into a problem goes through (ValidUtf8, IsValidUtf8).
#include <charconv>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "api/http.h"
#include "api/requests.h"
#include "tests/fuzz/fuzz_checks.h"

namespace {

using handkin::fuzz::Check;

// IsValidUtf8 against nlohmann's encoder (its own RFC 3629 decoder): the strings ValidUtf8
// gives are exactly those a dump() does not throw on.
bool NlohmannDumps(const std::string& s) {
  try {
    (void)nlohmann::json(s).dump();
    return true;
  } catch (const nlohmann::json::type_error&) {
    return false;
  }
}

void CheckUtf8(std::string_view s) {
  const bool valid = handkin::IsValidUtf8(s);
  const std::string repaired = handkin::ValidUtf8(s);
  Check(handkin::IsValidUtf8(repaired), "IsValidUtf8(ValidUtf8(x))");
  if (valid) Check(repaired == s, "ValidUtf8(x) == x for valid x");
  Check(handkin::ValidUtf8(repaired) == repaired, "ValidUtf8 is idempotent");
  Check(NlohmannDumps(std::string(s)) == valid, "IsValidUtf8 agrees with nlohmann's encoder");
  Check(NlohmannDumps(repaired), "nlohmann dumps ValidUtf8(x)");
}

// `refusal`: also check the problem a refusal becomes (once per parameter: it is the costly
// part, and the same text goes into it whatever the range).
void CheckInteger(std::string_view key, std::string_view text, int64_t min, int64_t max,
                  bool refusal) {
  const handkin::StatusOr<int64_t> v = handkin::api::IntegerParam(key, text, min, max);
  if (v.ok()) {
    Check(*v >= min && *v <= max, "an accepted integer parameter is within its range");
  } else {
    Check(v.status().reason() == "query-invalid", "an integer parameter's refusal",
          v.status().ToString());
    if (refusal) handkin::fuzz::CheckRefusal(v.status(), "IntegerParam");
  }
  // A plain decimal number within the range is accepted as itself.
  int64_t n = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
  if (ec == std::errc() && end == text.data() + text.size() && std::to_string(n) == text &&
      n >= min && n <= max) {
    Check(v.ok() && *v == n, "a canonical in-range integer is accepted as itself");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input = handkin::fuzz::AsText(data, size);
  CheckUtf8(input);

  // The input as a path segment and as a query component.
  const std::string path = handkin::api::PercentDecodePath(input);
  const std::string query = handkin::api::PercentDecode(input);
  Check(path.size() <= input.size(), "decoding never lengthens");
  Check(path.size() == query.size(), "the two decodings differ only in '+'");
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] != query[i]) {
      Check(path[i] == '+' && query[i] == ' ', "the two decodings differ only in '+'");
    }
  }
  if (input.find('%') == std::string_view::npos) {
    Check(path == input, "a segment without '%' decodes to itself ('+' stays a plus)");
  }
  CheckUtf8(path);
  CheckUtf8(query);
  // A decoded segment is echoed into a 404 problem's detail and instance.
  handkin::fuzz::CheckRefusal(handkin::NotFoundError("hand-not-found", "no hand " + path),
                              "a path in a problem");

  // The input as a query string.
  const std::map<std::string, std::string> params = handkin::api::ParseQuery(input);
  for (const auto& [key, value] : params) {
    CheckUtf8(key);
    CheckUtf8(value);
    CheckInteger(key, value, 1, 1000, /*refusal=*/true);  // page_size
    CheckInteger(key, value, 1, handkin::api::kMaxRepeats, false);
    CheckInteger(key, value, 0, handkin::api::kMaxSeed, false);
    CheckInteger(key, value, std::numeric_limits<int64_t>::min(),
                 std::numeric_limits<int64_t>::max(), false);
    // propagated=
    const handkin::StatusOr<bool> flag = handkin::api::BooleanParam(key, value);
    if (flag.ok()) {
      Check(*flag == (value == "1" || value == "true"), "a yes/no parameter reads as written");
    } else {
      Check(value != "0" && value != "1" && value != "true" && value != "false",
            "a yes/no parameter's four spellings are accepted");
      handkin::fuzz::CheckRefusal(flag.status(), "BooleanParam");
    }
  }
  return 0;
}
