#include "core/mocap/comparison.h"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>

#include "core/hand/topology.h"

namespace handkin {
namespace {

bool IsPalmJoint(const std::string& name) {
  return name.rfind("IMC", 0) == 0;
}

struct Sample {
  std::vector<double> rot, trans;
};

struct Source {
  Sample joints, fingers;
  std::map<std::string, Sample> per_joint;
};

StatusOr<Source> Residuals(const nlohmann::json& model) {
  if (!model.is_object() || !model.contains("joints") || !model["joints"].is_array())
    return InvalidArgumentError("model-invalid", "a model JSON has joints");
  Source s;
  for (const auto& j : model["joints"]) {
    const std::string name = j.value("name", "");
    if (!j.value("fitted", false) || IsPalmJoint(name) || !j.contains("posture_errors")) continue;
    for (const auto& [posture, e] : j["posture_errors"].items()) {
      if (!e.contains("rot_deg") || !e["rot_deg"].is_number()) continue;
      s.joints.rot.push_back(e["rot_deg"].get<double>());
      s.joints.trans.push_back(e["trans_mm"].get<double>());
      s.per_joint[name].rot.push_back(e["rot_deg"].get<double>());
      s.per_joint[name].trans.push_back(e["trans_mm"].get<double>());
    }
  }
  if (model.contains("chains") && model["chains"].is_array()) {
    for (const auto& c : model["chains"])
      for (const auto& p : c.value("postures", nlohmann::json::array()))
        for (const auto& r : p.value("residuals", nlohmann::json::array())) {
          s.fingers.rot.push_back(r.value("rot_deg", 0.0));
          s.fingers.trans.push_back(r.value("trans_mm", 0.0));
        }
  }
  return s;
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return NAN;
  const double m = Mean(v);
  double ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

nlohmann::json Summary(const std::vector<double>& v) {
  const auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); };
  return {{"mean", num(Mean(v))}, {"sd", num(Sd(v))}, {"n", v.size()}};
}

nlohmann::json Compare(const char* what, const char* quantity, const char* unit,
                       const std::vector<double>& mri, const std::vector<double>& mocap,
                       double alpha) {
  nlohmann::json c = {
      {"residuals", what},       {"quantity", quantity}, {"unit", unit},  {"mri", Summary(mri)},
      {"mocap", Summary(mocap)}, {"t", nullptr},         {"df", nullptr}, {"p", nullptr},
      {"significant", nullptr}};
  if (const auto t = UnpairedTTest(mri, mocap); t.ok()) {
    c["t"] = t->t;
    c["df"] = t->df;
    c["p"] = t->p;
    c["significant"] = t->p < alpha;
  }
  return c;
}

}  // namespace

StatusOr<TTest> UnpairedTTest(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2)
    return InvalidArgumentError("comparison-empty", "a t-test needs two values in each sample");
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double sa = Sd(a), sb = Sd(b);
  const double pooled = ((na - 1) * sa * sa + (nb - 1) * sb * sb) / (na + nb - 2);
  TTest out;
  out.df = na + nb - 2;
  const double se = std::sqrt(pooled * (1 / na + 1 / nb));
  if (se == 0) {
    out.t = Mean(a) == Mean(b) ? 0 : std::copysign(INFINITY, Mean(a) - Mean(b));
    out.p = Mean(a) == Mean(b) ? 1 : 0;
    return out;
  }
  out.t = (Mean(a) - Mean(b)) / se;
  const boost::math::students_t dist(out.df);
  out.p = 2 * boost::math::cdf(boost::math::complement(dist, std::abs(out.t)));
  return out;
}

StatusOr<nlohmann::json> CompareModels(const nlohmann::json& mri_model,
                                       const nlohmann::json& mocap_model, double alpha) {
  HANDKIN_ASSIGN_OR_RETURN(const Source mri, Residuals(mri_model));
  HANDKIN_ASSIGN_OR_RETURN(const Source mocap, Residuals(mocap_model));
  nlohmann::json joints = nlohmann::json::array();
  for (const JointInfo& j : AllJoints()) {
    const std::string name(j.name);
    const auto a = mri.per_joint.find(name), b = mocap.per_joint.find(name);
    if (a == mri.per_joint.end() || b == mocap.per_joint.end()) continue;
    const auto side = [](const Sample& s) {
      return nlohmann::json{
          {"rot_mean_deg", Mean(s.rot)}, {"trans_mean_mm", Mean(s.trans)}, {"n", s.rot.size()}};
    };
    joints.push_back({{"joint", name}, {"mri", side(a->second)}, {"mocap", side(b->second)}});
  }
  if (joints.empty()) {
    return InvalidArgumentError("comparison-empty",
                                "the two models have no fitted finger or thumb joint in common");
  }
  nlohmann::json comparisons = nlohmann::json::array();
  comparisons.push_back(
      Compare("single joints", "rotation", "deg", mri.joints.rot, mocap.joints.rot, alpha));
  comparisons.push_back(
      Compare("single joints", "translation", "mm", mri.joints.trans, mocap.joints.trans, alpha));
  comparisons.push_back(
      Compare("whole fingers", "rotation", "deg", mri.fingers.rot, mocap.fingers.rot, alpha));
  comparisons.push_back(
      Compare("whole fingers", "translation", "mm", mri.fingers.trans, mocap.fingers.trans, alpha));
  return nlohmann::json{{"mri_model", mri_model.value("id", nlohmann::json())},
                        {"mocap_model", mocap_model.value("id", nlohmann::json())},
                        {"alpha", alpha},
                        {"test", "two-tailed Student's t-test, unpaired, pooled variance"},
                        {"comparisons", comparisons},
                        {"joints", joints}};
}

namespace {

std::string Fixed(const nlohmann::json& v, int digits) {
  return v.is_number() ? fmt::format("{:.{}f}", v.get<double>(), digits) : "-";
}

// p-values span many decades: 0.079, 0.0012, 3.4e-09.
std::string PValue(const nlohmann::json& v) {
  if (!v.is_number()) return "-";
  const double p = v.get<double>();
  return p >= 0.001 ? fmt::format("{:.3g}", p) : fmt::format("{:.1e}", p);
}

constexpr const char* kMriColour = "#1b9e77";
constexpr const char* kMocapColour = "#d95f02";

// Four groups (single joints / whole fingers x rotation / translation), two bars each, with
// one standard deviation as a whisker: Fig. 10's layout.
std::string MeansPlot(const nlohmann::json& comparisons) {
  const double w = 640, h = 260, left = 50, bottom = 40, top = 20;
  double top_value = 0;
  for (const auto& c : comparisons)
    for (const char* s : {"mri", "mocap"})
      if (c[s]["mean"].is_number())
        top_value =
            std::max(top_value, c[s]["mean"].get<double>() +
                                    (c[s]["sd"].is_number() ? c[s]["sd"].get<double>() : 0));
  top_value = top_value > 0 ? top_value * 1.1 : 1;
  const auto y = [&](double v) { return h - bottom - v / top_value * (h - bottom - top); };
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' font-size='11'>"
      "<line x1='{}' y1='{}' x2='{}' y2='{}' stroke='#333'/>",
      w, h, left, y(0), w - 10, y(0));
  // A value axis (degrees for the rotation groups, millimetres for the translation ones).
  for (int k = 0; k <= 4; ++k) {
    const double v = top_value * k / 4;
    svg += fmt::format(
        "<line x1='{0}' x2='{1}' y1='{2:.1f}' y2='{2:.1f}' stroke='#ddd'/>"
        "<text x='{3}' y='{4:.1f}' text-anchor='end'>{5:.2g}</text>",
        left, w - 10, y(v), left - 4, y(v) + 4, v);
  }
  svg += fmt::format("<text x='4' y='{}'>deg / mm</text>", top - 6);
  const double group = (w - left - 20) / 4;
  for (size_t g = 0; g < comparisons.size(); ++g) {
    const auto& c = comparisons[g];
    for (int s = 0; s < 2; ++s) {
      const nlohmann::json& side = c[s == 0 ? "mri" : "mocap"];
      if (!side["mean"].is_number()) continue;
      const double mean = side["mean"].get<double>();
      const double sd = side["sd"].is_number() ? side["sd"].get<double>() : 0;
      const double x = left + g * group + 20 + s * 40;
      svg += fmt::format(
          "<rect x='{:.1f}' y='{:.1f}' width='34' height='{:.1f}' fill='{}'><title>{} {}: {:.2f} "
          "{} (sd {:.2f}, n {})</title></rect>",
          x, y(mean), y(0) - y(mean), s == 0 ? kMriColour : kMocapColour, s == 0 ? "MRI" : "MoCap",
          c["residuals"].get<std::string>(), mean, c["unit"].get<std::string>(), sd,
          side["n"].get<int>());
      svg +=
          fmt::format("<line x1='{0:.1f}' x2='{0:.1f}' y1='{1:.1f}' y2='{2:.1f}' stroke='#333'/>",
                      x + 17, y(mean + sd), y(std::max(0.0, mean - sd)));
    }
    svg += fmt::format(
        "<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>{} ({})</text>"
        "<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>{}, p = {}</text>",
        left + g * group + 57, h - 24, c["residuals"].get<std::string>(),
        c["quantity"].get<std::string>() == "rotation" ? "deg" : "mm", left + g * group + 57,
        h - 10, c["quantity"].get<std::string>(), PValue(c["p"]));
  }
  svg += fmt::format(
      "<rect x='{0}' y='4' width='10' height='10' fill='{1}'/><text x='{2}' y='13'>MRI</text>"
      "<rect x='{3}' y='4' width='10' height='10' fill='{4}'/><text x='{5}' y='13'>MoCap</text>",
      w - 150, kMriColour, w - 136, w - 90, kMocapColour, w - 76);
  return svg + "</svg>";
}

}  // namespace

std::string ComparisonHtml(const nlohmann::json& c) {
  std::string html =
      "<h2>MRI versus motion capture</h2><p>Mean residual discrepancies of the model fitted to "
      "each source; " +
      c.value("test", std::string()) + fmt::format(", alpha = {}.</p>", c.value("alpha", 0.05));
  html += MeansPlot(c["comparisons"]);
  html +=
      "<table><tr><th>residuals</th><th>quantity</th><th>MRI mean</th><th>sd</th><th>n</th>"
      "<th>MoCap mean</th><th>sd</th><th>n</th><th>t</th><th>p</th><th>significant</th></tr>";
  for (const auto& r : c["comparisons"]) {
    html += fmt::format(
        "<tr><td>{}</td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        r["residuals"].get<std::string>(), r["quantity"].get<std::string>(),
        r["unit"].get<std::string>(), Fixed(r["mri"]["mean"], 2), Fixed(r["mri"]["sd"], 2),
        r["mri"]["n"].get<int>(), Fixed(r["mocap"]["mean"], 2), Fixed(r["mocap"]["sd"], 2),
        r["mocap"]["n"].get<int>(), Fixed(r["t"], 2), PValue(r["p"]),
        r["significant"].is_boolean() ? (r["significant"].get<bool>() ? "yes" : "no") : "-");
  }
  html +=
      "</table><table><tr><th>joint</th><th>MRI rot. deg</th><th>MRI trans. mm</th>"
      "<th>MoCap rot. deg</th><th>MoCap trans. mm</th></tr>";
  for (const auto& j : c["joints"]) {
    html += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                        j["joint"].get<std::string>(), Fixed(j["mri"]["rot_mean_deg"], 2),
                        Fixed(j["mri"]["trans_mean_mm"], 2), Fixed(j["mocap"]["rot_mean_deg"], 2),
                        Fixed(j["mocap"]["trans_mean_mm"], 2));
  }
  return html + "</table>";
}

std::string ComparisonPage(const nlohmann::json& c) {
  return "<!doctype html><html><head><meta charset='utf-8'><title>MRI versus MoCap</title>"
         "<style>body{font-family:sans-serif;margin:2rem}table{border-collapse:collapse;"
         "margin:1rem 0}td,th{border-bottom:1px solid #ddd;padding:.2rem .6rem;"
         "text-align:right}</style></head><body>" +
         ComparisonHtml(c) + "</body></html>\n";
}

}  // namespace handkin
