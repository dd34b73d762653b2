#include "core/io/json_parse.h"

#include <fmt/format.h>

namespace handkin {

StatusOr<int64_t> IntegerMember(const nlohmann::json& object, const char* key, int64_t min,
                                int64_t max, const char* reason) {
  const nlohmann::json& v = object[key];
  const bool integral = v.is_number_integer() &&
                        !(v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(max));
  if (!integral || v.get<int64_t>() < min || v.get<int64_t>() > max) {
    return InvalidArgumentError(reason,
                                fmt::format("{} must be an integer from {} to {}", key, min, max));
  }
  return v.get<int64_t>();
}

int JsonNestingDepth(std::string_view text, int stop_at) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    switch (c) {
      case '"': in_string = true; break;
      case '[':
      case '{':
        if (++depth > deepest) {
          deepest = depth;
          if (deepest > stop_at) return deepest;
        }
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default: break;
    }
  }
  return deepest;
}

StatusOr<nlohmann::json> ParseJson(std::string_view text, int max_depth) {
  if (JsonNestingDepth(text, max_depth) > max_depth) {
    return InvalidArgumentError(
        "json-too-deep",
        fmt::format("the JSON document nests arrays and objects more than {} deep", max_depth));
  }
  // nlohmann reports a syntax error by a discarded value but a number beyond double (1e400)
  // by an exception, even without allow_exceptions: both are the document's fault.
  try {
    nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (!j.is_discarded()) return j;
    // Parsed again with exceptions only to say where: the text is known to be shallow now.
    [[maybe_unused]] const nlohmann::json again = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return InvalidArgumentError("json-malformed",
                                fmt::format("the document is not valid JSON (at byte {})", e.byte));
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgumentError("json-malformed",
                                fmt::format("the document is not usable JSON (error {})", e.id));
  }
  return InvalidArgumentError("json-malformed", "the document is not valid JSON");
}

std::string DumpJson(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', /*ensure_ascii=*/false, nlohmann::json::error_handler_t::replace);
}

}  // namespace handkin
