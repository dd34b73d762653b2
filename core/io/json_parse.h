// The one way JSON text becomes a document in handkin. nlohmann::json parses iteratively but
// copies, compares and dumps recursively, so a deeply nested document from a client would
// overflow the stack far from where it was parsed. ParseJson measures the nesting before
// parsing and refuses what is deeper than `max_depth`; it never throws.
//
//   HANDKIN_ASSIGN_OR_RETURN(nlohmann::json body, ParseJson(request.body));
//
// Errors (kInvalidArgument): "json-malformed" (not JSON, with the byte offset), "json-too-deep".
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>

#include "core/util/status.h"

namespace handkin {

inline constexpr int kMaxJsonDepth = 64;

StatusOr<nlohmann::json> ParseJson(std::string_view text, int max_depth = kMaxJsonDepth);

// The nesting depth of arrays and objects in `text` (0 for a scalar), counted without parsing
// (strings and their escapes are skipped); stops counting once `stop_at` is exceeded.
int JsonNestingDepth(std::string_view text, int stop_at);

// The integer member `key` of `object` in [min, max], or kInvalidArgument `reason` naming it.
// JSON numbers beyond int64 are kept by nlohmann as unsigned or float: both are refused by
// range, never truncated. `object` must contain `key`.
StatusOr<int64_t> IntegerMember(const nlohmann::json& object, const char* key, int64_t min,
                                int64_t max, const char* reason);

// dump() that cannot throw: invalid UTF-8 in strings is replaced (U+FFFD).
std::string DumpJson(const nlohmann::json& j, int indent = -1);

}  // namespace handkin
