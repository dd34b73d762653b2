// The report and the comparison of two sources as documents: GET /v1/models/{model}/report
// (JSON, or the same numbers as CSV) and GET /v1/models/{model}/comparison. The records are
// core/export/report.h and core/mocap/comparison.h; the HTML pages are rendered from the
// records (core/export/report_html.h).
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "core/export/report.h"
#include "core/mocap/comparison.h"

namespace handkin {

// {"model", "hand", "dof", "limits", "joints", "presets", "postures", "repeatability",
//  "comparison"?}: see docs/design.md, section 5.6.
nlohmann::json ReportJson(const Report& report);
// The report in long form, one number per row: section,name,posture,field,value.
std::string ReportCsv(const Report& report);

// {"alpha", "test", "mri_model", "mocap_model", "comparisons": [{"residuals": "single joints"|
// "whole fingers", "quantity": "rotation"|"translation", "unit", "mri": {mean, sd, n},
// "mocap": {...}, "t", "df", "p", "significant"}], "joints": [{joint, mri: {rot_mean_deg,
// trans_mean_mm, n}, mocap: ...}]}; null where a sample is too small for a number.
nlohmann::json ComparisonJson(const Comparison& comparison);

}  // namespace handkin
