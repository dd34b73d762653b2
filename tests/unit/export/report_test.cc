// The discrepancy report from a stored model and its poses: Fig. 7's DoF per preset as the
// selection gives them, Table I from the poses' sigmas, and the CSV carrying the JSON's
// numbers.
#include "core/export/report.h"

#include <gtest/gtest.h>

#include <sstream>

#include "core/export/report_html.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/model_json.h"
#include "core/phantom/phantom.h"
#include "server/thread_pool.h"

namespace handkin {
namespace {

struct Fitted {
  nlohmann::json model, poses;
  HandFit fit;
};

const Fitted& F() {
  static const Fitted f = [] {
    ThreadPool pool;
    Progress& progress = NoProgress();
    PhantomOptions options;
    options.postures.count = 20;
    options.model.sdf_spacing_mm = 1.0;
    const PhantomTruth truth = SimulateTruth(options, pool).value();
    const PoseSet poses = PoseSet::NoisyFromTruth(truth, DegToRad(1.0), 0.1, 4);
    HandFitOptions o;
    o.joint.loocv = false;
    Fitted out;
    out.fit = FitHand(poses, o, pool, progress).value();
    out.model = ModelJson(out.fit, poses, {"m", "h", nullptr});
    out.poses = poses.ToJson();
    return out;
  }();
  return f;
}

TEST(Report, PresetDofIsWhatTheSelectionGives) {
  const nlohmann::json report = ReportJson(F().model, F().poses).value();
  ASSERT_EQ(report["joints"].size(), static_cast<size_t>(kJointCount));
  ASSERT_EQ(report["presets"].size(), 3u);
  for (const auto& p : report["presets"]) {
    HandFit fit = F().fit;
    SelectTypes(fit, HandFitOptions::Preset(p["preset"].get<std::string>())->limits);
    EXPECT_EQ(p["dof"].get<int>(), fit.dof) << p["preset"];
  }
  for (const auto& j : report["joints"]) {
    EXPECT_EQ(j["candidates"].size(), 8u);
    EXPECT_FALSE(j["ranges"].empty());
  }
  // The literature beside the ranges (Section III-D).
  const auto& pip3 = report["joints"][Index(Joint::kPIP3)];
  EXPECT_NE(pip3["ranges"][0]["literature"].get<std::string>().find("90"), std::string::npos);
}

TEST(Report, RepeatabilityTableFromTheSigmas) {
  const nlohmann::json report = ReportJson(F().model, F().poses).value();
  const auto& table = report["repeatability"];
  ASSERT_EQ(table.size(), static_cast<size_t>(kBoneCount) + 1);  // every bone, then all
  EXPECT_EQ(table.back()["bone"], "all");
  EXPECT_NEAR(table.back()["sigma_r_mean_deg"].get<double>(), 1.0, 1e-9);  // as recorded
  EXPECT_EQ(report["postures"].size(), F().poses["poses"].size());
  int with_model = 0;
  for (const auto& p : report["postures"]) with_model += p["model_rot_deg"].is_number();
  EXPECT_EQ(with_model, 20 * 18);  // every bone but MC2 has a joint
}

TEST(Report, CsvCarriesTheSameNumbers) {
  const nlohmann::json report = ReportJson(F().model, F().poses).value();
  const std::string csv = ReportCsv(report);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "section,name,posture,field,value");
  int rows = 0, checked = 0;
  while (std::getline(in, line)) {
    ++rows;
    if (line.rfind("joint,MCP3,,rot_mean_deg,", 0) == 0) {
      EXPECT_DOUBLE_EQ(std::stod(line.substr(line.rfind(',') + 1)),
                       report["joints"][Index(Joint::kMCP3)]["rot_mean_deg"].get<double>());
      ++checked;
    }
    if (line.rfind("preset,complex,,dof,", 0) == 0) {
      EXPECT_EQ(std::stoi(line.substr(line.rfind(',') + 1)),
                report["presets"][2]["dof"].get<int>());
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2);
  EXPECT_GT(rows, 1000);
  EXPECT_FALSE(ReportJson(nlohmann::json::array(), F().poses).ok());
  EXPECT_FALSE(ReportJson(F().model, nlohmann::json::object()).ok());
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Report, HtmlIsOneSelfContainedPageWithPlotsAndTables) {
  const nlohmann::json report = ReportJson(F().model, F().poses).value();
  const std::string html = ReportHtml(report);
  EXPECT_EQ(html.rfind("<!doctype html>", 0), 0u);
  EXPECT_EQ(Count(html, "<svg"), 4u);  // two bar charts, the scatter, the histogram
  EXPECT_EQ(Count(html, "<svg"), Count(html, "</svg>"));
  EXPECT_EQ(Count(html, "<table"), Count(html, "</table>"));
  EXPECT_EQ(Count(html, "<tr>"), Count(html, "</tr>"));
  // Nothing fetched from elsewhere (the SVG namespace is a name, not a download).
  EXPECT_EQ(Count(html, "src="), 0u);
  EXPECT_EQ(Count(html, "href="), 0u);
  EXPECT_EQ(Count(html, "http"), Count(html, "http://www.w3.org/2000/svg"));
  for (const JointInfo& j : AllJoints())
    EXPECT_NE(html.find(std::string(j.name)), std::string::npos) << j.name;
  // One scatter point per pose with a modelled discrepancy.
  EXPECT_EQ(Count(html, "<circle"), 20u * 18u);
}

}  // namespace
}  // namespace handkin
