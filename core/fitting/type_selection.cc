#include "core/fitting/type_selection.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

namespace handkin {

std::string_view NameOf(Selection s) {
  switch (s) {
    case Selection::kLimits: return "limits";
    case Selection::kLoocv: return "loocv";
    case Selection::kBic: return "bic";
  }
  return "limits";
}

std::optional<Selection> SelectionFromName(std::string_view name) {
  for (Selection s : {Selection::kLimits, Selection::kLoocv, Selection::kBic})
    if (name == NameOf(s)) return s;
  return std::nullopt;
}

bool MeetsLimits(const Discrepancy& d, const ModelLimits& l) {
  return d.rot_mean_deg <= l.rot_deg && d.trans_mean_mm <= l.trans_mm;
}

int StructuralParameters(JointType type) {
  const JointTypeInfo& info = InfoOf(type);
  const int pairs = info.axes * (info.axes - 1) / 2;
  const int directions = 2 * info.axes - (info.orthogonal ? pairs : 0);
  const int points = info.axes == 1 ? 2 : info.intersecting ? 3 : 2 * info.axes;
  return directions + points + (info.coupled ? 1 : 0);
}

bool Simpler(JointType a, JointType b) {
  const auto key = [](JointType t) {
    return std::make_tuple(InfoOf(t).dof, StructuralParameters(t), static_cast<int>(t));
  };
  return key(a) < key(b);
}

namespace {

// n and k of Bic(), or nothing for a fit without postures.
struct Counts {
  double n, k;
};

std::optional<Counts> CountsOf(const JointTypeFitResult& fit) {
  const double kept = static_cast<double>(InlierRows(fit).size());
  if (kept == 0 || fit.inlier.size() != fit.postures.size() || !std::isfinite(fit.chi_square))
    return std::nullopt;  // not fitted
  return Counts{6.0 * kept, StructuralParameters(fit.type) + InfoOf(fit.type).dof * kept};
}

}  // namespace

double NoiseScale(const std::vector<JointTypeFitResult>& candidates) {
  double least = INFINITY;
  for (const JointTypeFitResult& c : candidates) {
    const std::optional<Counts> counts = CountsOf(c);
    if (counts && counts->n > counts->k)
      least = std::min(least, c.chi_square / (counts->n - counts->k));
  }
  return std::isfinite(least) ? std::max(least, 1.0) : 1.0;
}

double Bic(const JointTypeFitResult& fit, double noise_scale) {
  const std::optional<Counts> counts = CountsOf(fit);
  if (!counts) return INFINITY;
  return fit.chi_square / noise_scale + counts->k * std::log(counts->n);
}

namespace {

double Excess(const Discrepancy& d, const ModelLimits& l) {
  return std::max(d.rot_mean_deg / l.rot_deg, d.trans_mean_mm / l.trans_mm);
}

// Type indices, simplest first.
std::vector<size_t> BySimplicity(const std::vector<JointTypeFitResult>& candidates) {
  std::vector<size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return Simpler(candidates[a].type, candidates[b].type); });
  return order;
}

const Discrepancy& FullData(const JointTypeFitResult& c) {
  return c.discrepancy;
}

const Discrepancy& CrossValidated(const JointTypeFitResult& c) {
  return *c.loocv;
}

// The first type (JointType order, the paper's) whose `measure` meets the limits, else the
// closest; meets_limits always of the full-data discrepancies.
TypeChoice ByLimits(const std::vector<JointTypeFitResult>& candidates, const ModelLimits& limits,
                    const Discrepancy& (*measure)(const JointTypeFitResult&)) {
  for (const JointTypeFitResult& c : candidates)
    if (MeetsLimits(measure(c), limits)) return {c.type, MeetsLimits(c.discrepancy, limits)};
  const auto closest =
      std::min_element(candidates.begin(), candidates.end(), [&](const auto& a, const auto& b) {
        return Excess(measure(a), limits) < Excess(measure(b), limits);
      });
  return {closest->type, MeetsLimits(closest->discrepancy, limits)};
}

}  // namespace

TypeChoice ChooseType(const std::vector<JointTypeFitResult>& candidates, Selection rule,
                      const ModelLimits& limits) {
  if (rule == Selection::kBic) {
    const double scale = NoiseScale(candidates);
    const auto best = std::min_element(
        candidates.begin(), candidates.end(),
        [scale](const auto& a, const auto& b) { return Bic(a, scale) < Bic(b, scale); });
    return {best->type, MeetsLimits(best->discrepancy, limits)};
  }
  const bool cross_validated = std::all_of(candidates.begin(), candidates.end(),
                                           [](const auto& c) { return c.loocv.has_value(); });
  if (rule == Selection::kLoocv && cross_validated)
    return ByLimits(candidates, limits, CrossValidated);
  return ByLimits(candidates, limits, FullData);
}

std::vector<JointType> IndistinguishableSimplerTypes(
    const std::vector<JointTypeFitResult>& candidates, JointType selected) {
  // Within 6 either way the evidence is not "strong" (Kass and Raftery 1995). A simpler type
  // far below is preferred by the data, not merely not ruled out: not listed.
  constexpr double kStrongEvidence = 6;
  std::vector<JointType> out;
  const double scale = NoiseScale(candidates);
  const double selected_bic = Bic(candidates[static_cast<size_t>(selected)], scale);
  for (size_t t : BySimplicity(candidates)) {
    if (!Simpler(candidates[t].type, selected)) break;
    if (std::abs(Bic(candidates[t], scale) - selected_bic) < kStrongEvidence)
      out.push_back(candidates[t].type);
  }
  return out;
}

}  // namespace handkin
