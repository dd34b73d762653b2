// Which of a joint's eight fitted types (joint_fit.h) the model takes, by one of three rules,
// and which simpler types the data cannot tell apart from it.
//
//   limits  The paper's (Section III-A): the simplest type whose weighted-mean discrepancies
//           meet both limits; when none does, the one closest to them (the least
//           max(rot / rot_limit, trans / trans_limit)), marked as not meeting them.
//   loocv   The limits on the cross-validated discrepancies instead of the full-data ones:
//           the simplest type whose leave-one-out means meet both limits (none: the closest).
//           What a posture the fit has not seen would show; it guards the axes' structure,
//           not the number of coordinates (a left-out posture's angles are fitted to it, so a
//           three-axis joint follows any rotation). Needs the cross-validation.
//   bic     The least Bayesian information criterion chi^2 / s + k ln n, with the residuals
//           in their own confidences (JointTypeFitResult::chi_square; so it needs the
//           weights and sigmas that mean it) and s the factor by which the joint's residuals
//           show the sigmas to understate the noise (NoiseScale, at least 1), n = 6 x
//           kept postures (three rotational and three translational residuals each) and k the
//           type's structural parameters (axis directions and points, the coupling) plus one
//           per coordinate and posture: a coordinate must explain more than noise in every
//           posture to pay for itself.
//
// Simpler means fewer coordinates, then fewer structural parameters (Simpler()). Whatever the
// rule, a joint lists the simpler types the data does not tell from the selected one: those
// whose BIC is within 6 of it (below "strong" evidence on Kass and Raftery's scale) - e.g.
// CMC1 2na vs 2ona vs 2oia, MCP1 with one axis or two.
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include "core/fitting/joint_fit.h"

namespace handkin {

struct ModelLimits {
  double rot_deg = 6;
  double trans_mm = 3;
};

enum class Selection { kLimits, kLoocv, kBic };

std::string_view NameOf(Selection s);
std::optional<Selection> SelectionFromName(std::string_view name);

bool MeetsLimits(const Discrepancy& d, const ModelLimits& limits);

// Axis directions (two each, less one per orthogonal pair), axis points (three for
// intersecting axes, two per axis otherwise: a point's place along its own axis is not seen)
// and the coupling.
int StructuralParameters(JointType type);

// Whether `a` is simpler than `b`: fewer coordinates, then fewer structural parameters.
bool Simpler(JointType a, JointType b);

// How far a joint's residuals exceed what its poses' sigmas say, as a variance ratio: the
// least reduced chi^2, chi^2 / (n - k), over its types that leave degrees of freedom (n, k
// as for Bic), and at least 1. Registration's sigmas are its repeatability, not its accuracy,
// and a chi^2 in sigmas that are too small makes every coordinate that follows the error look
// worth its price; the type that explains the joint best shows by how much. (It cannot help
// where the error is systematic: the demo's DIP5 poses are off in a way a second axis
// follows, with every richer type's reduced chi^2 below 1.) Sigmas that overstate the error are
// left as they are (the richest types would otherwise set the scale by following noise).
double NoiseScale(const std::vector<JointTypeFitResult>& candidates);

// The fit's information criterion (above), its chi^2 divided by `noise_scale` (NoiseScale of
// the joint's candidates; 1: the sigmas as they are); +inf for a fit without postures.
double Bic(const JointTypeFitResult& fit, double noise_scale = 1);

struct TypeChoice {
  JointType type = JointType::k1a;
  bool meets_limits = false;
};

// `candidates`: every type, in JointType order. The loocv rule falls back to the full-data
// discrepancies for a joint without cross-validation.
TypeChoice ChooseType(const std::vector<JointTypeFitResult>& candidates, Selection rule,
                      const ModelLimits& limits);

// The types simpler than `selected` whose BIC is within 6 of its, simplest first.
std::vector<JointType> IndistinguishableSimplerTypes(
    const std::vector<JointTypeFitResult>& candidates, JointType selected);

}  // namespace handkin
