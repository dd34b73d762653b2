#include "core/mocap/comparison.h"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <iterator>
#include <map>
#include <numeric>

#include "core/hand/topology.h"

namespace handkin {
namespace {

bool IsPalmJoint(Joint j) {
  return j == Joint::kIMC3 || j == Joint::kIMC4 || j == Joint::kIMC5;
}

struct Sample {
  std::vector<double> rot, trans;
};

struct Source {
  Sample joints, fingers;
  std::map<Joint, Sample> per_joint;
};

Source Residuals(const Model& model) {
  Source s;
  for (const ModelJoint& j : model.joints) {
    if (!j.fitted || IsPalmJoint(j.joint)) continue;
    for (const auto& [posture, e] : j.posture_errors) {
      if (!std::isfinite(e.rot_deg) || !std::isfinite(e.trans_mm)) continue;
      // Every posture counts, those a joint's outlier test left out too: a source's wrong
      // poses are part of its error, and both sources are measured alike.
      s.joints.rot.push_back(e.rot_deg);
      s.joints.trans.push_back(e.trans_mm);
      s.per_joint[j.joint].rot.push_back(e.rot_deg);
      s.per_joint[j.joint].trans.push_back(e.trans_mm);
    }
  }
  if (model.chains) {
    for (const ModelChain& c : *model.chains)
      for (const ModelChainPosture& p : c.postures)
        for (const BoneResidual& r : p.residuals) {
          if (!std::isfinite(r.rot_deg) || !std::isfinite(r.trans_mm)) continue;
          s.fingers.rot.push_back(r.rot_deg);
          s.fingers.trans.push_back(r.trans_mm);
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

SampleSummary Summary(const std::vector<double>& v) {
  return {Mean(v), Sd(v), v.size()};
}

SourceComparison Compare(const char* what, const char* quantity, const char* unit,
                         const std::vector<double>& mri, const std::vector<double>& mocap,
                         double alpha) {
  SourceComparison c{what, quantity, unit, Summary(mri), Summary(mocap), std::nullopt, false};
  if (const auto t = UnpairedTTest(mri, mocap); t.ok()) {
    c.test = *t;
    c.significant = t->p < alpha;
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

StatusOr<Comparison> CompareModels(const Model& mri_model, const Model& mocap_model, double alpha) {
  const Source mri = Residuals(mri_model), mocap = Residuals(mocap_model);
  Comparison out;
  out.mri_model = mri_model.id;
  out.mocap_model = mocap_model.id;
  out.alpha = alpha;
  for (const auto& [joint, a] : mri.per_joint) {  // Joint order
    const auto b = mocap.per_joint.find(joint);
    if (b == mocap.per_joint.end()) continue;
    const auto side = [](const Sample& s) {
      return JointResiduals{Mean(s.rot), Mean(s.trans), s.rot.size()};
    };
    out.joints.push_back({joint, side(a), side(b->second)});
  }
  if (out.joints.empty()) {
    return InvalidArgumentError("comparison-empty",
                                "the two models have no fitted finger or thumb joint in common");
  }
  out.comparisons = {
      Compare("single joints", "rotation", "deg", mri.joints.rot, mocap.joints.rot, alpha),
      Compare("single joints", "translation", "mm", mri.joints.trans, mocap.joints.trans, alpha),
      Compare("whole fingers", "rotation", "deg", mri.fingers.rot, mocap.fingers.rot, alpha),
      Compare("whole fingers", "translation", "mm", mri.fingers.trans, mocap.fingers.trans, alpha)};
  return out;
}

namespace {

// "-" for what is not a number; infinities (a t of identical samples) as fmt writes them.
std::string Fixed(double v, int digits) {
  return std::isnan(v) ? "-" : fmt::format("{:.{}f}", v, digits);
}

// p-values span many decades: 0.079, 0.0012, 3.4e-09.
std::string PValue(const std::optional<TTest>& t) {
  if (!t) return "-";
  return t->p >= 0.001 ? fmt::format("{:.3g}", t->p) : fmt::format("{:.1e}", t->p);
}

constexpr const char* kMriColour = "#1b9e77";
constexpr const char* kMocapColour = "#d95f02";

// Four groups (single joints / whole fingers x rotation / translation), two bars each, with
// one standard deviation as a whisker: Fig. 10's layout.
std::string MeansPlot(const std::vector<SourceComparison>& comparisons) {
  const double w = 640, h = 260, left = 50, bottom = 40, top = 20;
  const auto sd_or_0 = [](const SampleSummary& s) { return std::isfinite(s.sd) ? s.sd : 0.0; };
  double top_value = 0;
  for (const SourceComparison& c : comparisons)
    for (const SampleSummary* s : {&c.mri, &c.mocap})
      if (std::isfinite(s->mean)) top_value = std::max(top_value, s->mean + sd_or_0(*s));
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
    const SourceComparison& c = comparisons[g];
    for (int s = 0; s < 2; ++s) {
      const SampleSummary& side = s == 0 ? c.mri : c.mocap;
      if (!std::isfinite(side.mean)) continue;
      const double mean = side.mean, sd = sd_or_0(side);
      const double x = left + g * group + 20 + s * 40;
      svg += fmt::format(
          "<rect x='{:.1f}' y='{:.1f}' width='34' height='{:.1f}' fill='{}'><title>{} {}: {:.2f} "
          "{} (sd {:.2f}, n {})</title></rect>",
          x, y(mean), y(0) - y(mean), s == 0 ? kMriColour : kMocapColour, s == 0 ? "MRI" : "MoCap",
          c.residuals, mean, c.unit, sd, side.n);
      svg +=
          fmt::format("<line x1='{0:.1f}' x2='{0:.1f}' y1='{1:.1f}' y2='{2:.1f}' stroke='#333'/>",
                      x + 17, y(mean + sd), y(std::max(0.0, mean - sd)));
    }
    svg += fmt::format(
        "<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>{} ({})</text>"
        "<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>{}, p = {}</text>",
        left + g * group + 57, h - 24, c.residuals, c.quantity == "rotation" ? "deg" : "mm",
        left + g * group + 57, h - 10, c.quantity, PValue(c.test));
  }
  svg += fmt::format(
      "<rect x='{0}' y='4' width='10' height='10' fill='{1}'/><text x='{2}' y='13'>MRI</text>"
      "<rect x='{3}' y='4' width='10' height='10' fill='{4}'/><text x='{5}' y='13'>MoCap</text>",
      w - 150, kMriColour, w - 136, w - 90, kMocapColour, w - 76);
  return svg + "</svg>";
}

}  // namespace

std::string ComparisonHtml(const Comparison& c) {
  std::string html = fmt::format(
      "<h2>MRI versus motion capture</h2><p>Mean residual discrepancies of the model fitted to "
      "each source; {}, alpha = {}.</p>",
      Comparison::kTest, c.alpha);
  html += MeansPlot(c.comparisons);
  html +=
      "<table><tr><th>residuals</th><th>quantity</th><th>MRI mean</th><th>sd</th><th>n</th>"
      "<th>MoCap mean</th><th>sd</th><th>n</th><th>t</th><th>p</th><th>significant</th></tr>";
  for (const SourceComparison& r : c.comparisons) {
    html += fmt::format(
        "<tr><td>{}</td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        r.residuals, r.quantity, r.unit, Fixed(r.mri.mean, 2), Fixed(r.mri.sd, 2), r.mri.n,
        Fixed(r.mocap.mean, 2), Fixed(r.mocap.sd, 2), r.mocap.n, r.test ? Fixed(r.test->t, 2) : "-",
        PValue(r.test), r.test ? (r.significant ? "yes" : "no") : "-");
  }
  html +=
      "</table><table><tr><th>joint</th><th>MRI rot. deg</th><th>MRI trans. mm</th>"
      "<th>MoCap rot. deg</th><th>MoCap trans. mm</th></tr>";
  for (const JointComparison& j : c.joints) {
    html +=
        fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    NameOf(j.joint), Fixed(j.mri.rot_mean_deg, 2), Fixed(j.mri.trans_mean_mm, 2),
                    Fixed(j.mocap.rot_mean_deg, 2), Fixed(j.mocap.trans_mean_mm, 2));
  }
  return html + "</table>";
}

std::string ComparisonPage(const Comparison& c) {
  return "<!doctype html><html><head><meta charset='utf-8'><title>MRI versus MoCap</title>"
         "<style>body{font-family:sans-serif;margin:2rem}table{border-collapse:collapse;"
         "margin:1rem 0}td,th{border-bottom:1px solid #ddd;padding:.2rem .6rem;"
         "text-align:right}</style></head><body>" +
         ComparisonHtml(c) + "</body></html>\n";
}

}  // namespace handkin
