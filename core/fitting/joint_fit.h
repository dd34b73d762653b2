// One joint fitted with one joint type: axis orientations and angles (eq. 11, rotation_fit.h),
// then axis positions (eq. 13), then both refined together on rotations and translations
// (joint_refinement.h; optional), the discrepancies between measured and modelled motion, and
// leave-one-out cross-validation (Section II-E).
//
// Positions: the modelled displacement of the distal centroid (eq. 14 for intersecting axes,
// eq. 15 otherwise) is linear in the axis points, so eq. 13 is a weighted linear least-squares
// problem and is solved exactly. A point's position along its own axis moves nothing and
// cannot be seen in the data; it is pinned, by a vanishing Tikhonov term, to the point
// nearest the joint (midway between the two bones' centroids).
//
// Postures registration got wrong: a pose that is off by tens of degrees, whatever its
// reported sigma, would otherwise decide the joint's type - a hinge cannot follow it, a
// three-axis joint can, so the simplest type that meets the limits becomes a more complex
// one. The outlier test is the joint's, not each type's: after every type is fitted to every
// posture (FitEveryType; FitHand does the same in parallel), the type that explains the
// joint (the simplest whose median residual is near the least of all types) names the
// postures whose residual under it stands far above that median (OutlierOptions,
// NextOutliers), and every type is fitted again without them, so all types are compared on
// the same postures. A left-out posture keeps its angles
// (found with the refitted axes) and its residuals; the discrepancies and the cross-validation
// are the others'.
//
// Why that type decides: under a type that lacks a motion the joint has (a hinge for a
// joint that also abducts) the postures that show most of that motion stand out - they are
// the evidence for the missing axis, not errors - while under the right type or a richer one
// they do not; a pose registration got wrong stands out under the right type, and a richer
// type may follow it (three axes follow any rotation; a small bone's rotation error about its
// centroid moves it little), which is why the simplest type near the least median decides.
// What the test cannot tell apart: a wrong pose that the joint's own type can follow, or
// motion only a few postures show, each far beyond every other residual; hence at most a
// tenth of the postures may go, and every left-out posture is reported for a person to see.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/fitting/joint_observations.h"
#include "core/fitting/rotation_fit.h"
#include "core/kinematics/joint_axes.h"

namespace handkin {

struct Discrepancy {
  double rot_mean_deg = 0;  // weighted by w_r (eq. 12)
  double rot_max_deg = 0;
  double trans_mean_mm = 0;  // weighted by w_t (eq. 16)
  double trans_max_mm = 0;
};

// A posture is left out of the joint's fits when, under the type that explains the joint best,
// its rotational residual exceeds both `factor` x the median rotational residual and
// `min_rot_deg`, or its translational residual both `factor` x their median and
// `min_trans_mm`; at most floor(max_fraction x postures) are left out, the largest first (none
// with fewer than 1 / max_fraction postures).
struct OutlierOptions {
  bool enabled = true;
  double factor = 5;
  double min_rot_deg = 4;
  double min_trans_mm = 2;
  double max_fraction = 0.1;
  // The type whose residuals decide: the simplest whose median residual (each residual over the
  // floors) is at most median_within x the least median of all types + median_slack: within
  // the noise of the richest type's.
  double median_within = 1.5;
  double median_slack = 0.25;
  bool IsValid(std::string* why) const;
};

// How eq. 13 places the axes (FitAxisPositions).
struct AxisPositionOptions {
  // Eq. 13 is linear in the axis points, but its regressors (the rotations by the angles of
  // eq. 11) carry the angles' error, and least squares on regressors with error is biased
  // towards zero (regression dilution): where a joint turns little against that error, its
  // axis is drawn towards the bones' centroids - on the phantom IMC3 (6 degrees of motion at
  // 1.5 degrees of error per pose) by 7.7 mm, three times its bootstrap radius, which cannot
  // see a bias every resample shares. On: corrected least squares - the angles' expected
  // share of A^T A subtracted, their error as large as the rotation residuals show (eq. 12's
  // sigma_r gives each row's share), and the proximal bone's rotational error's pull towards
  // its centroid given back. Off: eq. 13 as the paper writes it.
  bool correct_angle_error = true;
  // The correction takes at most this share of any direction's information, in [0, 1).
  double max_correction = 0.5;
  bool IsValid(std::string* why) const;
};

struct JointFitOptions {
  RotationFitOptions rotation;
  OutlierOptions outliers;
  // After eq. 11 and eq. 13, refine axes, positions and angles on rotations and translations
  // together (joint_refinement.h) - for every type fitted, and the cross-validation's folds.
  // FitHand refines only the selected types (HandFitOptions::refine_selected), which costs a
  // fraction of this. 3ona joints are always refined so (they need it).
  bool refine_jointly = false;
  AxisPositionOptions positions;
  bool loocv = true;
  // The leave-one-out refits start from the full-data fit, a posture's worth away from their
  // optimum; a looser tolerance there changes the cross-validation figures by far less than
  // their own spread and makes them several times faster (see the fitting benchmark).
  RotationFitOptions loocv_rotation{.max_iterations = 50, .tolerance = 1e-6};
};

// How well one fitted axis is known (core/fitting/axis_uncertainty.h computes it).
struct AxisUncertainty {
  double direction_deg_95 = 0;  // half-angle of the cone holding 95 % of the resampled axes
  double position_mm_95 = 0;    // radius, at the axis point nearest the joint
  std::string method = "bootstrap";
  int resamples = 0;
};

// A posture left out of a type's fit (OutlierOptions), with its residuals under that type's
// refitted axes and why it was left out.
struct LeftOutPosture {
  std::string posture;
  double rot_deg = 0;
  double trans_mm = 0;
  std::string reason;  // "rotation 24.1 deg > 5 x median 1.90 deg (1a)"
};

struct JointTypeFitResult {
  Joint joint = Joint::kMCP2;
  JointType type = JointType::k1a;
  JointAxes axes;                           // reference posture, scanner frame
  std::vector<std::string> postures;        // one per observation row
  std::vector<std::vector<double>> angles;  // per posture, radians
  std::vector<double> rot_error_deg;        // per posture
  std::vector<double> trans_error_mm;       // per posture
  std::vector<bool> inlier;                 // per posture: false where left out
  std::vector<LeftOutPosture> left_out;     // the postures the outlier test left out
  Discrepancy discrepancy;                  // of the inliers
  std::optional<Discrepancy> loocv;  // each inlier left out in turn: weighted means and maxima
  // The kept postures' residuals as -2 ln likelihood, summed: 3 theta^2 / sigma_r^2 +
  // 3 d^2 / (sigma_t^2 + sigma_r^2 lever^2 / 3) (the sigmas of the whole error, eqs. 5-6; the
  // lever the distance between the two bones' centroids, over which eq. 8's displacement
  // inherits the parent's rotational error). What type selection by BIC weighs.
  double chi_square = 0;
  double cost = 0;  // eq. 11
  bool converged = false;
  // One per axis; empty unless computed (FitHand does it for the selected types).
  std::vector<AxisUncertainty> uncertainty;
};

// The joint's reference point: midway between its bones' centroids.
Eigen::Vector3d JointReferencePoint(const JointObservations& obs);

// Eq. 13 for given axes and angles; rows other than `skip`. Returns one point per axis (all
// equal for intersecting types).
std::vector<Eigen::Vector3d> FitAxisPositions(const JointObservations& obs, JointType type,
                                              const std::vector<Eigen::Vector3d>& directions,
                                              double coupling,
                                              const std::vector<std::vector<double>>& angles,
                                              int skip, const AxisPositionOptions& options = {});

// The rows of `obs` that `fit` kept (all of them when it left none out).
std::vector<size_t> InlierRows(const JointTypeFitResult& fit);

// One type fitted to every posture of `obs` but those named in `leave_out` (whose reasons the
// result's left_out repeats).
JointTypeFitResult FitJointType(const JointObservations& obs, JointType type,
                                const JointFitOptions& options,
                                const std::vector<LeftOutPosture>& leave_out = {});

// Whether two types model rotations alike - the same axes, constraints, parametrisation and
// starts, and a frame the rotations decide: eq. 11 does not see where the axes lie, so 2ona's
// rotations are 2oia's and 2na's are 2ia's, and one solution serves both.
bool SameRotationModel(JointType a, JointType b);

// The joint types grouped by SameRotationModel, each group in JointType order.
std::vector<std::vector<JointType>> RotationModelGroups();

// FitJointType for each of `types`, solving eq. 11 once for those with the rotation model of
// the first (SameRotationModel); results in the order of `types`, each equal to its own
// FitJointType.
std::vector<JointTypeFitResult> FitJointTypes(const JointObservations& obs,
                                              std::span<const JointType> types,
                                              const JointFitOptions& options,
                                              const std::vector<LeftOutPosture>& leave_out = {});

// Leave-one-out cross-validation of a fitted type (Section II-E): each posture `fit` kept is
// left out in turn, the type refitted without it (warm-started from `fit`, with
// options.loocv_rotation), and the bone moved as close as the refitted joint allows to the
// left-out pose; sets fit.loocv to the weighted means and maxima. `obs` is the observation
// set `fit` was fitted to; nothing happens with fewer than 3 kept postures. FitJointType does
// this itself when options.loocv; FitHand calls it only for the types that need it.
void CrossValidate(const JointObservations& obs, JointTypeFitResult& fit,
                   const JointFitOptions& options);

// `fit` (of `obs`, as FitJointType returned it) refined on rotations and translations together
// (joint_refinement.h), started from its own axes, points and angles, with the postures it
// left out still out; its cross-validation is carried over unchanged.
JointTypeFitResult RefineJointType(const JointObservations& obs, const JointTypeFitResult& fit,
                                   const JointFitOptions& options);

// One round of the joint's outlier test, given every type fitted with the same postures left
// out: the postures to leave out next, or none when they are the ones already left out.
std::optional<std::vector<LeftOutPosture>> NextOutliers(
    const std::vector<JointTypeFitResult>& candidates, const OutlierOptions& options);

// Every type fitted to the joint, in JointType order, with the joint's outlier test (at most
// three rounds) when options.outliers.enabled, and every type cross-validated after the last
// round when options.loocv.
std::vector<JointTypeFitResult> FitEveryType(const JointObservations& obs,
                                             const JointFitOptions& options);

}  // namespace handkin
