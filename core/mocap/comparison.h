// MRI versus motion capture (Sections II-F and III-G): the residual discrepancies of a model
// fitted to each source, for single joints and for whole fingers, and whether their means
// differ - the two-tailed Student's t-test for unpaired samples (pooled variance, Boost.Math),
// alpha = 5 %, null hypothesis "the mean residuals are equal".
//
// Samples: single joints - the selected type's residual in every posture of the 15 finger and
// thumb joints (CMC1 ... DIP5; the palm is modelled differently by the two); whole fingers -
// every bone's residual in every posture of the finger chain fits (Section II-F: global pose
// plus joint angles, 1 mm weighted as 1 degree). Both read from model JSONs as stored.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/util/status.h"

namespace handkin {

struct TTest {
  double t = 0;
  double df = 0;
  double p = 1;  // two-tailed
};

// Student's t-test for two unpaired samples with pooled variance. Needs two values in each.
StatusOr<TTest> UnpairedTTest(const std::vector<double>& a, const std::vector<double>& b);

// {"alpha", "comparisons": [{"residuals": "single joints"|"whole fingers", "quantity":
// "rotation"|"translation", "unit", "mri": {mean, sd, n}, "mocap": {...}, "t", "df", "p",
// "significant"}], "joints": [{joint, mri: {rot_mean_deg, trans_mean_mm, n}, mocap: ...}]}.
// kInvalidArgument "model-invalid" for documents of another shape, "comparison-empty" when the
// models share no joint.
StatusOr<nlohmann::json> CompareModels(const nlohmann::json& mri_model,
                                       const nlohmann::json& mocap_model, double alpha = 0.05);

// The comparison as an HTML section (inline SVG: a Fig. 10-like plot of the four mean
// residuals per source with their standard deviations, and per joint), for the report page.
std::string ComparisonHtml(const nlohmann::json& comparison);
// The same section as a page of its own (GET .../comparison?format=html, handkin
// compare-sources --html).
std::string ComparisonPage(const nlohmann::json& comparison);

}  // namespace handkin
