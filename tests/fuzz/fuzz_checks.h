// What every fuzz target asserts besides "no sanitizer report": a broken invariant aborts
// with a line saying which, so that libFuzzer keeps the input as a crash.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "api/http.h"
#include "api/problem.h"
#include "core/util/status.h"
#include "core/util/utf8.h"

namespace handkin::fuzz {

[[noreturn]] inline void Fail(std::string_view what, std::string_view detail = {}) {
  std::fprintf(stderr, "fuzz check failed: %.*s%s%.*s\n", static_cast<int>(what.size()),
               what.data(), detail.empty() ? "" : ": ", static_cast<int>(detail.size()),
               detail.data());
  std::abort();
}

inline void Check(bool ok, std::string_view what, std::string_view detail = {}) {
  if (!ok) Fail(what, detail);
}

// HANDKIN_FUZZ_VERBOSE=1: each target says what it made of an input (for checking that the
// seeds reach what they are meant to: `HANDKIN_FUZZ_VERBOSE=1 build-fuzz/T corpus/T/*`).
inline bool Verbose() {
  static const bool verbose = std::getenv("HANDKIN_FUZZ_VERBOSE") != nullptr;
  return verbose;
}

inline void Say(std::string_view where, std::string_view what) {
  if (Verbose()) {
    std::fprintf(stderr, "fuzz: %.*s: %.*s\n", static_cast<int>(where.size()), where.data(),
                 static_cast<int>(what.size()), what.data());
  }
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A refusal of a client's input, as the service sends it: a 4xx problem+json (a 5xx would
// blame the server for the client's bytes) with a reason, whose body is valid UTF-8 JSON that
// reads back. Response::Problem is what the handlers call; it must not throw on any status.
inline void CheckRefusal(const Status& status, std::string_view where) {
  Say(where, status.ToString());
  Check(!status.ok(), "a refusal is not OK", where);
  Check(!status.reason().empty(), "a refusal has a reason", where);
  const int http = api::HttpStatusOf(status.code());
  Check(http >= 400 && http < 500, "a client's input is refused with a 4xx",
        std::string(where) + ": " + status.ToString());
  const api::Response response = api::Response::Problem(status, "/fuzz");
  Check(response.status == http, "the problem keeps its status", where);
  Check(IsValidUtf8(response.body), "a problem body is valid UTF-8", where);
  const nlohmann::json back = nlohmann::json::parse(response.body, nullptr, /*allow_exceptions=*/false);
  Check(back.is_object() && back.contains("type") && back["type"].is_string() &&
            back["type"].get<std::string>().rfind(api::kProblemTypeBase, 0) == 0,
        "a problem body reads back with its type", where);
}

}  // namespace handkin::fuzz
