// The discrepancy report (issue 6's JSON and CSV; the HTML page is built on the same JSON):
// made from a model JSON and the hand's pose JSON as the service stores them, so any stored
// model can be reported.
//
//   joints       per joint: selected type, DoF, axes, weighted mean/max discrepancies and LOOCV
//                of every candidate type, ranges of motion per coordinate beside what the
//                literature the paper cites says (Section III-D)
//   presets      the model's DoF at each preset (Fig. 7's table), from the candidates
//   postures     per posture and bone: measured vs modelled discrepancy of the bone's joint,
//                sigma_r, sigma_t, status and flags
//   repeatability  Table I: sigma_r and sigma_t min/max/mean per bone and over all bones
//
// The CSV is the same numbers in long form: section,name,posture,field,value.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "core/util/status.h"

namespace handkin {

// kInvalidArgument "model-invalid" / "poses-invalid" for documents of another shape.
StatusOr<nlohmann::json> ReportJson(const nlohmann::json& model, const nlohmann::json& poses);
std::string ReportCsv(const nlohmann::json& report);

}  // namespace handkin
