// The discrepancy report from a stored model and its poses: Fig. 7's DoF per preset as the
// selection gives them, Table I from the poses' sigmas, and the CSV carrying the JSON's
// numbers. The model and poses go through their documents, as the service stores them.
#include "core/export/report.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <png.h>

#include <cstdlib>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

#include "api/json/report_json.h"
#include "core/export/report_html.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/model_json.h"
#include "core/io/pose_json.h"
#include "core/io/pose_set_json.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

struct Fitted {
  Model model;
  std::vector<PoseRecord> poses;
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
    const PoseSet poses = NoisyTruthPoses(truth, DegToRad(1.0), 0.1, 4);
    HandFitOptions o;
    o.joint.loocv = false;
    Fitted out;
    out.fit = FitHand(poses, o, pool, progress).value();
    // As stored and read back: the documents, then the records.
    out.model = ModelFromJson(ModelJson(ModelOf(out.fit, poses, {.id = "m", .hand = "h"}))).value();
    const nlohmann::json documents = PoseSetJson(poses);
    for (const auto& p : documents["poses"]) out.poses.push_back(PoseRecordFromJson(p).value());
    return out;
  }();
  return f;
}

nlohmann::json ReportDocument() {
  return ReportJson(BuildReport(F().model, F().poses));
}

TEST(Report, PresetDofIsWhatTheSelectionGives) {
  const nlohmann::json report = ReportDocument();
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
  const nlohmann::json report = ReportDocument();
  const auto& table = report["repeatability"];
  ASSERT_EQ(table.size(), static_cast<size_t>(kBoneCount) + 1);  // every bone, then all
  EXPECT_EQ(table.back()["bone"], "all");
  EXPECT_NEAR(table.back()["sigma_r_mean_deg"].get<double>(), 1.0, 1e-9);  // as recorded
  EXPECT_EQ(report["postures"].size(), F().poses.size());
  int with_model = 0;
  for (const auto& p : report["postures"]) with_model += p["model_rot_deg"].is_number();
  EXPECT_EQ(with_model, 20 * 18);  // every bone but MC2 has a joint
}

TEST(Report, CsvCarriesTheSameNumbers) {
  const nlohmann::json report = ReportDocument();
  const std::string csv = ReportCsv(BuildReport(F().model, F().poses));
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
}

TEST(Report, ShowsThePosturesAJointLeftOutWithTheirReasons) {
  Model m = F().model;
  m.joints[Index(Joint::kDIP5)].left_out = {
      {"p03", 12.5, 0.4, "rotation 12.5 deg > 5 x median 0.90 deg (1a)"}};
  const Report report = BuildReport(m, F().poses);
  const nlohmann::json dip5 = ReportJson(report)["joints"][Index(Joint::kDIP5)];
  ASSERT_EQ(dip5["left_out"].size(), 1u);
  EXPECT_EQ(dip5["left_out"][0]["posture"], "p03");
  EXPECT_TRUE(ReportJson(report)["joints"][Index(Joint::kDIP4)]["left_out"].empty());
  EXPECT_NE(ReportCsv(report).find("left_out,DIP5,p03,rot_deg,12.5"), std::string::npos);
  const std::string html = ReportHtml(report);
  EXPECT_NE(html.find("title=\"rotation 12.5 deg &gt; 5 x median 0.90 deg (1a)\">p03<"),
            std::string::npos);
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Report, HtmlIsOneSelfContainedPageWithPlotsAndTables) {
  const nlohmann::json report = ReportDocument();
  const std::string html = ReportHtml(BuildReport(F().model, F().poses));
  EXPECT_EQ(html.rfind("<!doctype html>", 0), 0u);
  EXPECT_EQ(Count(html, "<svg"), 4u);  // two bar charts, the scatter, the histogram
  EXPECT_EQ(Count(html, "<svg"), Count(html, "</svg>"));
  EXPECT_EQ(Count(html, "<table"), Count(html, "</table>"));
  EXPECT_EQ(Count(html, "<tr>"), Count(html, "</tr>"));
  // Nothing fetched from elsewhere (the SVG namespace is a name, not a download).
  EXPECT_EQ(Count(html, "src="), 0u);
  // One link: to the model's viewer on the server the page came from.
  EXPECT_EQ(Count(html, "href="), 1u);
  EXPECT_NE(html.find("href=\"/v1/models/m/viewer\""), std::string::npos);
  EXPECT_EQ(Count(html, "http"), Count(html, "http://www.w3.org/2000/svg"));
  for (const JointInfo& j : AllJoints())
    EXPECT_NE(html.find(std::string(j.name)), std::string::npos) << j.name;
  // One scatter point per pose with a modelled discrepancy.
  EXPECT_EQ(Count(html, "<circle"), 20u * 18u);
}

// The title names the hand, the model, its preset and DoF; the hand's figure, when given,
// opens the page; every candidate type of every joint is in one table beside the others.
TEST(Report, TitleFigureAndEveryTypeSideBySide) {
  Report r = BuildReport(F().model, F().poses);
  r.hand_name = "subject 7 <right>";
  r.figure_svg = "<svg xmlns='http://www.w3.org/2000/svg'><title>hand</title></svg>";
  const std::string html = ReportHtml(r);
  EXPECT_NE(html.find("<title>handkin: hand subject 7 &lt;right&gt;, model m, " +
                      std::to_string(r.model.dof) + " DoF</title>"),
            std::string::npos);
  EXPECT_NE(html.find("<h1>Hand subject 7 &lt;right&gt;: model m</h1>"), std::string::npos);
  EXPECT_NE(html.find("the intermediate preset's limits"), std::string::npos);
  EXPECT_NE(html.find("<figure>" + r.figure_svg + "</figure>"), std::string::npos);
  EXPECT_LT(html.find("<figure>"), html.find("<h2>"));
  // The side-by-side table: a header per type with its DoF, a row per joint, a cell per type,
  // the selected one bold.
  const size_t table = html.find("<h2>Every joint type side by side</h2>");
  ASSERT_NE(table, std::string::npos);
  const std::string part = html.substr(table, html.find("</table>", table) - table);
  EXPECT_NE(part.find("2oia (2 DoF)"), std::string::npos);
  EXPECT_NE(part.find("3ona (3 DoF)"), std::string::npos);
  EXPECT_EQ(Count(part, "<tr>"), 1 + r.joints.size());
  EXPECT_EQ(Count(part, "<b>"), r.joints.size());
  EXPECT_EQ(Count(part, "<td"), r.joints.size() * (1 + kJointTypeCount));
}

// The bars are on a log scale: the selected types' small discrepancies, which decide the
// choice, are bars one can see beside candidates many times worse (on a linear scale to 4x
// the limit a 0.3 deg bar was 2.5 px), and their values are printed.
TEST(Report, SmallDiscrepanciesAreReadableInTheBarCharts) {
  const Report r = BuildReport(F().model, F().poses);
  const std::string html = ReportHtml(r);
  const std::regex selected("<rect [^>]*height='([0-9.]+)' fill='#[0-9a-f]+' stroke='#000'>");
  size_t bars = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), selected);
       it != std::sregex_iterator(); ++it, ++bars)
    EXPECT_GT(std::stod((*it)[1]), 20.0) << (*it)[0];
  EXPECT_EQ(bars, 2 * r.joints.size());  // rotation and translation charts
  EXPECT_NE(html.find("log scale"), std::string::npos);
  for (const ReportJoint& j : r.joints) {
    const double rot = r.model.joint(j.joint).discrepancy.rot_mean_deg;
    EXPECT_NE(html.find(fmt::format(">{:.2f}</text>", rot)), std::string::npos) << NameOf(j.joint);
  }
}

// Every number of the JSON report is in the CSV, in the same place and to the digit.
TEST(Report, EveryJsonNumberIsInTheCsv) {
  const nlohmann::json report = ReportDocument();
  std::map<std::string, std::string> csv;  // "section|name|posture|field" -> value
  std::istringstream in(ReportCsv(BuildReport(F().model, F().poses)));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    // RFC 4180: quoted fields may hold commas, "" is a quote.
    std::vector<std::string> cells(1);
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = !quoted;
      } else if (c == ',' && !quoted) {
        cells.emplace_back();
      } else {
        cells.back() += c;
      }
    }
    ASSERT_EQ(cells.size(), 5u) << line;
    csv[cells[0] + "|" + cells[1] + "|" + cells[2] + "|" + cells[3]] = cells[4];
  }
  size_t compared = 0;
  const auto compare = [&](const std::string& key_prefix, const nlohmann::json& object) {
    for (const auto& [field, value] : object.items()) {
      if (!value.is_number()) continue;
      const auto it = csv.find(key_prefix + field);
      ASSERT_NE(it, csv.end()) << key_prefix + field;
      EXPECT_EQ(nlohmann::json::parse(it->second), value) << key_prefix + field;
      ++compared;
    }
  };
  for (const auto& j : report["joints"]) {
    const std::string name = j["name"];
    compare("joint|" + name + "||", j);
    for (const auto& c : j["candidates"])
      compare("candidate|" + name + " " + c["type"].get<std::string>() + "||", c);
  }
  for (const auto& p : report["postures"])
    compare("pose|" + p["bone"].get<std::string>() + "|" + p["posture"].get<std::string>() + "|",
            p);
  for (const auto& r : report["repeatability"])
    compare("repeatability|" + r["bone"].get<std::string>() + "||", r);
  EXPECT_GT(compared, 2000u);
}

// The page as a person sees it: headless Chromium renders it to a PNG, which must show the
// plots (their colours) on a page that is not blank.
TEST(Report, HtmlRendersInHeadlessChromium) {
  ASSERT_EQ(std::system("command -v chromium >/dev/null"), 0)
      << "chromium is not installed (scripts/install-deps.sh installs it)";
  const nlohmann::json report = ReportDocument();
  testing::TempDir dir;
  const std::string html = dir.File("report.html"), png = dir.File("report.png");
  testing::WriteFile(html, ReportHtml(BuildReport(F().model, F().poses)));
  const std::string command = fmt::format(
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars "
      "--no-first-run --user-data-dir={} --window-size=1280,2400 --screenshot={} file://{} "
      ">{} 2>&1",
      dir.File("profile"), png, html, dir.File("chromium.log"));
  ASSERT_EQ(std::system(command.c_str()), 0) << testing::ReadFile(dir.File("chromium.log"));

  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&image, png.c_str())) << image.message;
  image.format = PNG_FORMAT_RGB;
  std::vector<uint8_t> rgb(PNG_IMAGE_SIZE(image));
  ASSERT_TRUE(png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr)) << image.message;
  EXPECT_EQ(image.width, 1280u);
  EXPECT_EQ(image.height, 2400u);
  size_t ink = 0, green = 0, purple = 0;
  const auto near = [](const uint8_t* p, int r, int g, int b) {
    return std::abs(p[0] - r) < 12 && std::abs(p[1] - g) < 12 && std::abs(p[2] - b) < 12;
  };
  for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
    const uint8_t* p = &rgb[i];
    if (p[0] < 200 || p[1] < 200 || p[2] < 200) ++ink;
    if (near(p, 0x1b, 0x9e, 0x77)) ++green;   // first type's bars, unflagged scatter points
    if (near(p, 0x75, 0x70, 0xb3)) ++purple;  // the histogram's bars
  }
  const double pixels = static_cast<double>(image.width) * image.height;
  EXPECT_GT(ink / pixels, 0.02) << "the page looks blank";
  EXPECT_GT(green, 500u);
  EXPECT_GT(purple, 500u);
}

}  // namespace
}  // namespace handkin
