// MRI versus motion capture (Sections II-F and III-G): the residual discrepancies of a model
// fitted to each source, for single joints and for whole fingers, and whether their means
// differ - the two-tailed Student's t-test for unpaired samples (pooled variance, Boost.Math),
// alpha = 5 %, null hypothesis "the mean residuals are equal".
//
// Samples: single joints - the selected type's residual in every posture of the 15 finger and
// thumb joints (CMC1 ... DIP5; the palm is modelled differently by the two); whole fingers -
// every bone's residual in every posture of the finger chain fits (Section II-F: global pose
// plus joint angles, 1 mm weighted as 1 degree). Both read from the models' records
// (core/fitting/model.h); the codec is api/json/report_json.h.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/fitting/model.h"
#include "core/util/status.h"

namespace handkin {

struct TTest {
  double t = 0;
  double df = 0;
  double p = 1;  // two-tailed
};

// Student's t-test for two unpaired samples with pooled variance. Needs two values in each.
StatusOr<TTest> UnpairedTTest(const std::vector<double>& a, const std::vector<double>& b);

struct SampleSummary {
  double mean = 0;  // NaN for an empty sample
  double sd = 0;    // NaN for fewer than two values
  size_t n = 0;
};

// One of the four comparisons of Fig. 10.
struct SourceComparison {
  std::string residuals;  // "single joints" or "whole fingers"
  std::string quantity;   // "rotation" or "translation"
  std::string unit;       // "deg" or "mm"
  SampleSummary mri, mocap;
  std::optional<TTest> test;  // none: a sample has fewer than two values
  bool significant = false;   // test->p < alpha
};

struct JointResiduals {
  double rot_mean_deg = 0;
  double trans_mean_mm = 0;
  size_t n = 0;
};

struct JointComparison {
  Joint joint = Joint::kMCP2;
  JointResiduals mri, mocap;
};

struct Comparison {
  std::optional<std::string> mri_model, mocap_model;  // the models' ids
  double alpha = 0.05;
  std::vector<SourceComparison> comparisons;  // single joints rot, trans; whole fingers rot, trans
  std::vector<JointComparison> joints;        // in Joint order, those both models fitted

  static constexpr const char* kTest = "two-tailed Student's t-test, unpaired, pooled variance";
};

// kInvalidArgument "comparison-empty" when the models share no fitted finger or thumb joint.
StatusOr<Comparison> CompareModels(const Model& mri_model, const Model& mocap_model,
                                   double alpha = 0.05);

// The comparison as an HTML section (inline SVG: a Fig. 10-like plot of the four mean
// residuals per source with their standard deviations, and per joint), for the report page.
std::string ComparisonHtml(const Comparison& comparison);
// The same section as a page of its own (GET .../comparison?format=html, handkin
// compare-sources --html).
std::string ComparisonPage(const Comparison& comparison);

}  // namespace handkin
