#include "core/export/report_html.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "core/export/hand_figure.h"
#include "core/geometry/rotation.h"
#include "core/kinematics/joint_type.h"

namespace handkin {
namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Num(double v, int digits = 2) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "-";
}

std::string Num(const std::optional<double>& v, int digits = 2) {
  return v ? Num(*v, digits) : "-";
}

// "P07, P31" with each one's reason as its tooltip; "-" when the fit kept every posture.
std::string LeftOut(const ModelJoint& j) {
  if (j.left_out.empty()) return "-";
  std::string out;
  for (const LeftOutPosture& p : j.left_out) {
    if (!out.empty()) out += ", ";
    out += fmt::format("<span title=\"{}\">{}</span>", Escape(p.reason), Escape(p.posture));
  }
  return out;
}

// "1a (1 DoF), 2cia (1 DoF)": the simpler types the data cannot tell from the selected one.
std::string Indistinguishable(const ModelJoint& j) {
  if (j.indistinguishable_from.empty()) return "-";
  std::string out;
  for (JointType t : j.indistinguishable_from)
    out += fmt::format("{}{} ({} DoF)", out.empty() ? "" : ", ", NameOf(t), InfoOf(t).dof);
  return out;
}

// "1.2&deg; / 0.4 mm" per axis, joined; "-" when the fit computed none.
std::string AxesKnownTo(const ModelJoint& j) {
  if (j.uncertainty.empty()) return "-";
  std::string out;
  for (const AxisUncertainty& u : j.uncertainty) {
    if (!out.empty()) out += "; ";
    out += fmt::format("{}&deg; / {} mm", Num(u.direction_deg_95, 1), Num(u.position_mm_95, 1));
  }
  return out;
}

using Measure = double (*)(const Discrepancy&);
double RotMean(const Discrepancy& d) {
  return d.rot_mean_deg;
}
double TransMean(const Discrepancy& d) {
  return d.trans_mean_mm;
}

// Grouped bars: per joint, one bar per candidate type, for `field`, on a log scale (the small
// values that decide the choice stay readable beside the worst candidates), with the selected
// type's value printed over its joint.
std::string CandidateBars(const Report& r, Measure measure, const char* field, const char* unit,
                          double limit) {
  const int w = 900, h = 270, left = 50, bottom = 40, top = 32;
  // Decades from a hundredth of a unit (or a tenth of the limit, if smaller) up past the
  // largest value and the limit.
  const double lo = std::pow(10.0, std::floor(std::log10(std::min(0.01, limit / 10))));
  double hi = std::max(limit, 10 * lo);
  for (const ReportJoint& j : r.joints)
    for (const ModelCandidate& c : r.model.joint(j.joint).candidates)
      if (std::isfinite(measure(c.discrepancy))) hi = std::max(hi, measure(c.discrepancy));
  const double log_lo = std::log10(lo), log_hi = std::ceil(std::log10(hi) + 1e-9);
  auto y = [&](double v) {
    // A value not computed (NaN) sits on the floor, as values below it do.
    const double clamped = std::isfinite(v) ? std::clamp(v, lo, std::pow(10.0, log_hi)) : lo;
    const double t = (std::log10(clamped) - log_lo) / (log_hi - log_lo);
    return (h - bottom) - t * (h - bottom - top);
  };
  const double slot = static_cast<double>(w - left - 10) / std::max<size_t>(1, r.joints.size());
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' role='img'>"
      "<line x1='{}' y1='{}' x2='{}' y2='{}' stroke='#000'/>",
      w, h, left, h - bottom, w - 10, h - bottom);
  for (int e = static_cast<int>(log_lo); e <= static_cast<int>(log_hi); ++e) {
    const double v = std::pow(10.0, e);
    svg += fmt::format(
        "<line x1='{}' y1='{:.1f}' x2='{}' y2='{:.1f}' stroke='#ddd'/>"
        "<text x='{}' y='{:.1f}' font-size='9' text-anchor='end'>{}</text>",
        left, y(v), w - 10, y(v), left - 3, y(v) + 3, v);
  }
  svg += fmt::format(
      "<line x1='{}' y1='{:.1f}' x2='{}' y2='{:.1f}' stroke='#b00' stroke-dasharray='4'/>"
      "<text x='{}' y='{:.1f}' font-size='10' fill='#b00'>limit {} {}</text>",
      left, y(limit), w - 10, y(limit), w - 90, y(limit) - 3, limit, unit);
  for (size_t i = 0; i < r.joints.size(); ++i) {
    const Joint joint = r.joints[i].joint;
    const ModelJoint& mj = r.model.joint(joint);
    const auto& cands = mj.candidates;
    const double bw = slot / (cands.size() + 1);
    for (size_t k = 0; k < cands.size(); ++k) {
      const double v = measure(cands[k].discrepancy);
      const double x = left + i * slot + k * bw;
      svg += fmt::format(
          "<rect x='{:.1f}' y='{:.1f}' width='{:.1f}' height='{:.1f}' fill='{}'{}>"
          "<title>{} {}: {:.3f} {}</title></rect>",
          x, y(v), bw * 0.9, (h - bottom) - y(v), JointTypeColour(cands[k].type),
          cands[k].type == mj.type() ? " stroke='#000'" : "", NameOf(joint), NameOf(cands[k].type),
          v, unit);
    }
    svg += fmt::format(
        "<text x='{:.1f}' y='{}' font-size='8' text-anchor='middle'>{}</text>"
        "<text x='{:.1f}' y='{}' font-size='9' transform='rotate(45 {:.1f} {})'>{}</text>",
        left + (i + 0.5) * slot, top - 4, Num(measure(mj.discrepancy)), left + i * slot,
        h - bottom + 12, left + i * slot, h - bottom + 12, NameOf(joint));
  }
  svg += fmt::format(
      "<text x='4' y='12' font-size='11'>{} ({}, log scale; the selected type's value over "
      "each joint, its bar outlined)</text></svg>",
      field, unit);
  return svg;
}

// Every candidate of every joint side by side: mean discrepancies (rotation / translation),
// with LOOCV and BIC as tooltips; the selected type bold, a type meeting the limits marked.
std::string CandidateTable(const Report& r) {
  std::string html = "<table><tr><th>joint</th>";
  for (const JointTypeInfo* t : AllJointTypes())
    html += fmt::format("<th title=\"{}\">{} ({} DoF)</th>", t->display_name, t->name, t->dof);
  html += "</tr>";
  for (const ReportJoint& row : r.joints) {
    const ModelJoint& j = r.model.joint(row.joint);
    html += fmt::format("<tr><td>{}</td>", NameOf(row.joint));
    for (const JointTypeInfo* t : AllJointTypes()) {
      const auto c = std::find_if(j.candidates.begin(), j.candidates.end(),
                                  [t](const ModelCandidate& m) { return m.type == t->type; });
      if (c == j.candidates.end()) {
        html += "<td>-</td>";
        continue;
      }
      std::string tip = c->meets_limits ? "meets the limits" : "over the limits";
      if (c->loocv)
        tip += fmt::format("; LOOCV {} deg / {} mm", Num(c->loocv->rot_mean_deg),
                           Num(c->loocv->trans_mean_mm));
      if (c->bic) tip += fmt::format("; BIC {}", Num(*c->bic, 1));
      if (c->left_out > 0) tip += fmt::format("; {} postures left out", c->left_out);
      const std::string cell =
          fmt::format("{}{} / {}", c->meets_limits ? "&#10003; " : "",
                      Num(c->discrepancy.rot_mean_deg), Num(c->discrepancy.trans_mean_mm));
      html += c->type == j.type() ? fmt::format("<td title='{}'><b>{}</b></td>", Escape(tip), cell)
                                  : fmt::format("<td title='{}'>{}</td>", Escape(tip), cell);
    }
    html += "</tr>";
  }
  return html + "</table>";
}

// Each pose: the modelled discrepancy (x: rotation, y: translation), like Fig. 10.
std::string PoseScatter(const Report& r) {
  const int w = 420, h = 320, left = 50, bottom = 40;
  double xmax = 1, ymax = 0.5;
  for (const ReportPose& p : r.postures) {
    if (!p.model) continue;
    xmax = std::max(xmax, p.model->rot_deg);
    ymax = std::max(ymax, p.model->trans_mm);
  }
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' role='img'>"
      "<line x1='{}' y1='{}' x2='{}' y2='{}' stroke='#000'/>"
      "<line x1='{}' y1='10' x2='{}' y2='{}' stroke='#000'/>",
      w, h, left, h - bottom, w - 10, h - bottom, left, left, h - bottom);
  for (const ReportPose& row : r.postures) {
    if (!row.model) continue;
    const PoseRecord& p = r.poses[row.pose];
    const double x = left + row.model->rot_deg / xmax * (w - left - 20);
    const double y = (h - bottom) - row.model->trans_mm / ymax * (h - bottom - 20);
    const bool flagged = p.status != PoseStatus::kOk;
    svg += fmt::format(
        "<circle cx='{:.1f}' cy='{:.1f}' r='2.5' fill='{}'><title>{} {}</title>"
        "</circle>",
        x, y, flagged ? "#d95f02" : "#1b9e77", Escape(p.posture), NameOf(p.bone));
  }
  svg += fmt::format(
      "<text x='{}' y='{}' font-size='11'>rotation (deg), max {:.1f}</text>"
      "<text x='4' y='12' font-size='11'>translation (mm), max {:.2f}</text></svg>",
      left + 80, h - 8, xmax, ymax);
  return svg;
}

// The poses a person should look at, most urgent first, with the path that produced each
// and its confidence; then how many poses each path produced.
std::string ReviewTable(const std::vector<PoseRecord>& poses) {
  std::vector<const PoseRecord*> review;
  std::map<std::string, int> paths;
  for (const PoseRecord& p : poses) {
    ++paths[p.path];
    if (p.review_priority > 0) review.push_back(&p);
  }
  std::stable_sort(review.begin(), review.end(), [](const auto* a, const auto* b) {
    return a->review_priority < b->review_priority;
  });
  std::string html =
      fmt::format("<h2>Poses to review ({} of {})</h2>", review.size(), poses.size());
  html += "<p>Paths:";
  for (const auto& [path, n] : paths) html += fmt::format(" {} {};", Escape(path), n);
  html +=
      "</p><table><tr><th>priority</th><th>posture</th><th>bone</th><th>reasons</th>"
      "<th>path</th><th>sigma_r (deg)</th><th>sigma_t (mm)</th></tr>";
  for (const PoseRecord* p : review) {
    std::string reasons;
    for (const std::string& f : p->flags) reasons += (reasons.empty() ? "" : ", ") + f;
    html += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td style='text-align:left'>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td></tr>",
        p->review_priority, Escape(p->posture), NameOf(p->bone), Escape(reasons), Escape(p->path),
        Num(p->sigma_r_deg), Num(p->sigma_t, 3));
  }
  return html + "</table>";
}

std::string SigmaHistogram(const std::vector<PoseRecord>& poses) {
  std::vector<double> v;
  for (const PoseRecord& p : poses)
    if (std::isfinite(p.sigma_r_deg)) v.push_back(p.sigma_r_deg);
  const int bins = 20, w = 420, h = 220, bottom = 30;
  const double max = v.empty() ? 1 : std::max(1e-9, *std::max_element(v.begin(), v.end()));
  std::vector<int> count(bins, 0);
  for (double x : v) ++count[std::min(bins - 1, static_cast<int>(x / max * bins))];
  const int top = std::max(1, *std::max_element(count.begin(), count.end()));
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' role='img'>", w, h);
  for (int b = 0; b < bins; ++b) {
    const double bh = static_cast<double>(count[b]) / top * (h - bottom - 10);
    svg += fmt::format(
        "<rect x='{:.1f}' y='{:.1f}' width='{:.1f}' height='{:.1f}' "
        "fill='#7570b3'><title>{}</title></rect>",
        10 + b * (w - 20.0) / bins, (h - bottom) - bh, (w - 20.0) / bins * 0.9, bh, count[b]);
  }
  svg += fmt::format(
      "<text x='10' y='{}' font-size='11'>sigma_r per pose, 0 to {:.2f} deg"
      "</text></svg>",
      h - 8, max);
  return svg;
}

}  // namespace

std::string ReportHtml(const Report& r) {
  const Model& m = r.model;
  const char* preset = PresetNameOf(m.limits);
  const std::string hand = r.hand_name.empty() ? m.hand.value_or("-") : r.hand_name;
  std::string html = fmt::format(
      "<!doctype html><html lang='en'><head><meta charset='utf-8'><title>handkin: hand {}, "
      "model {}, {} DoF</title>"
      "<style>body{{font-family:system-ui,sans-serif;margin:2rem;color:#222}}"
      "table{{border-collapse:collapse;margin:1rem 0}}td,th{{border-bottom:1px solid #ddd;"
      "padding:.15rem .5rem;text-align:right}}th:first-child,td:first-child{{text-align:left}}"
      "h2{{margin-top:2rem}}figure{{margin:1rem 0}}</style></head><body>",
      Escape(hand), Escape(m.id.value_or("-")), m.dof);
  html += fmt::format(
      "<h1>Hand {}: model {}</h1><p>{} DoF, {} at {} deg, {} mm; types chosen by {}.</p>",
      Escape(hand), Escape(m.id.value_or("-")), m.dof,
      preset ? fmt::format("the {} preset's limits", preset) : std::string("limits"),
      Num(m.limits.rot_deg, 1), Num(m.limits.trans_mm, 1), NameOf(m.selection));
  if (!r.figure_svg.empty()) html += "<figure>" + r.figure_svg + "</figure>";
  // The model in 3D, where the page came from the service (the link is the server's path).
  if (m.id) {
    html +=
        fmt::format("<p><a href=\"/v1/models/{}/viewer\">Open the model in the 3D viewer</a></p>",
                    Escape(*m.id));
  }
  html += "<h2>Discrepancy per joint and joint type</h2>";
  html += CandidateBars(r, RotMean, "rot_mean_deg", "deg", m.limits.rot_deg);
  html += CandidateBars(r, TransMean, "trans_mean_mm", "mm", m.limits.trans_mm);
  html += "<p>";
  for (const JointTypeInfo* t : AllJointTypes())
    html +=
        fmt::format("<span style='color:{}'>&#9632;</span> {} ", JointTypeColour(t->type), t->name);
  html +=
      "</p><h2>Every joint type side by side</h2>"
      "<p>Mean discrepancy, rotation (deg) / translation (mm), of each type fitted to each "
      "joint; the selected type in bold, &#10003; where a type meets the limits.</p>";
  html += CandidateTable(r);
  html +=
      "<h2>Joints</h2><table><tr><th>joint</th><th>type</th><th>DoF</th>"
      "<th>rot. mean</th><th>rot. max</th><th>trans. mean</th><th>trans. max</th>"
      "<th>LOOCV rot.</th><th>LOOCV trans.</th>"
      "<th title='per axis: the 95 % direction cone (deg) and position radius (mm) of a "
      "bootstrap over the postures'>axes known to (95 %)</th>"
      "<th title='postures whose residual was far above the joint&apos;s median: not fitted, "
      "not counted in the discrepancies'>postures left out</th>"
      "<th title='simpler types whose BIC is within 6 of the selected type&apos;s: the data "
      "does not show the selected type&apos;s extra structure'>not distinguishable "
      "from</th></tr>";
  for (const ReportJoint& row : r.joints) {
    const ModelJoint& j = m.joint(row.joint);
    const JointTypeInfo& type = InfoOf(j.type());
    const auto loocv = [&j](double Discrepancy::*member) {
      return j.loocv ? std::optional<double>((*j.loocv).*member) : std::nullopt;
    };
    html += fmt::format(
        "<tr><td>{}</td><td title=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        NameOf(row.joint), type.display_name, type.name, type.dof, Num(j.discrepancy.rot_mean_deg),
        Num(j.discrepancy.rot_max_deg), Num(j.discrepancy.trans_mean_mm),
        Num(j.discrepancy.trans_max_mm), Num(loocv(&Discrepancy::rot_mean_deg)),
        Num(loocv(&Discrepancy::trans_mean_mm)), AxesKnownTo(j), LeftOut(j), Indistinguishable(j));
  }
  html +=
      "</table><h2>Ranges of motion</h2><table><tr><th>coordinate</th><th>min (deg)</th>"
      "<th>max (deg)</th><th style='text-align:left'>literature (Kapandji)</th></tr>";
  for (const ReportJoint& row : r.joints)
    for (const ReportRange& g : row.ranges)
      html += fmt::format(
          "<tr><td>{}</td><td>{}</td><td>{}</td><td style='text-align:left'>{}"
          "</td></tr>",
          Escape(g.coordinate), Num(g.min_deg, 0), Num(g.max_deg, 0), Escape(g.literature));
  html +=
      "</table><h2>DoF per preset (Fig. 7)</h2><table><tr><th>preset</th><th>limits</th>"
      "<th>DoF</th></tr>";
  for (const ReportPreset& p : r.presets)
    html += fmt::format("<tr><td>{}</td><td>{} deg, {} mm</td><td>{}</td></tr>", p.name,
                        Num(p.limits.rot_deg, 0), Num(p.limits.trans_mm, 0), p.dof);
  html += "</table><h2>Poses: modelled discrepancy (like Fig. 10)</h2>";
  html += PoseScatter(r);
  html += SigmaHistogram(r.poses);
  html += ReviewTable(r.poses);
  html +=
      "<h2>Repeatability (Table I)</h2><table><tr><th>bone</th><th>n</th>"
      "<th>sigma_r min</th><th>max</th><th>mean (deg)</th><th>sigma_t min</th><th>max</th>"
      "<th>mean (mm)</th></tr>";
  for (const Repeatability& t : r.repeatability)
    html += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td></tr>",
        Escape(t.bone), t.n, Num(t.sigma_r_min_deg), Num(t.sigma_r_max_deg),
        Num(t.sigma_r_mean_deg), Num(t.sigma_t_min_mm, 3), Num(t.sigma_t_max_mm, 3),
        Num(t.sigma_t_mean_mm, 3));
  html += "</table>";
  // With ?mocap=: the comparison with the model fitted to motion capture (Fig. 10).
  if (r.comparison) html += ComparisonHtml(*r.comparison);
  html += "</body></html>\n";
  return html;
}

}  // namespace handkin
