#include "tests/support/axis_bound.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/geometry/rotation.h"
#include "core/kinematics/joint_axes.h"

namespace handkin {
namespace {

// Two unit vectors across `a`.
std::pair<Eigen::Vector3d, Eigen::Vector3d> Across(const Eigen::Vector3d& a) {
  const Eigen::Vector3d e1 = a.unitOrthogonal();
  return {e1, a.cross(e1)};
}

// The joint's axis parameters as perturbations of the true axes: a turn of the whole frame
// (orthogonal types) or two tangent components per direction; one shift of the common point
// (intersecting types) or two components across each axis of its point; the coupling (2cia).
// Points of non-intersecting axes are anchored at the feet of `at`, so that their parameters
// are the lines' offsets there.
class AxisParameters {
 public:
  AxisParameters(const JointAxes& truth, const Eigen::Vector3d& at) : truth_(truth) {
    const JointTypeInfo& info = InfoOf(truth.type);
    frame_ = info.orthogonal && truth.axes.size() > 1;
    intersecting_ = info.intersecting && truth.axes.size() > 1;  // a hinge: its line only
    coupled_ = info.coupled;
    for (JointAxis& a : truth_.axes)
      if (!intersecting_) a.point += (at - a.point).dot(a.direction) * a.direction;
    at_ = at;
  }

  int Count() const {
    const int n = static_cast<int>(truth_.axes.size());
    return (frame_ ? 3 : 2 * n) + (intersecting_ ? 3 : 2 * n) + (coupled_ ? 1 : 0);
  }
  const JointAxes& Truth() const { return truth_; }

  JointAxes Apply(const Eigen::VectorXd& g) const {
    JointAxes axes = truth_;
    int i = 0;
    const Eigen::Matrix3d turn =
        frame_ ? MatrixFromRotationVector(g.segment<3>(0)) : Eigen::Matrix3d::Identity();
    if (frame_) i = 3;
    for (JointAxis& a : axes.axes) {
      if (frame_) {
        a.direction = turn * a.direction;
      } else {
        const auto [e1, e2] = Across(a.direction);
        a.direction = (a.direction + g[i] * e1 + g[i + 1] * e2).normalized();
        i += 2;
      }
    }
    if (intersecting_) {
      for (JointAxis& a : axes.axes) a.point += g.segment<3>(i);
      i += 3;
    } else {
      for (size_t k = 0; k < axes.axes.size(); ++k) {
        const auto [e1, e2] = Across(truth_.axes[k].direction);
        axes.axes[k].point += g[i] * e1 + g[i + 1] * e2;
        i += 2;
      }
    }
    if (coupled_) axes.coupling += g[i];
    return axes;
  }

  // The linear maps from the parameters to axis k's direction error (3 x Count) and to its
  // line's offset at the foot of `at` (3 x Count).
  std::pair<Eigen::MatrixXd, Eigen::MatrixXd> ErrorMaps(size_t k) const {
    const int n = static_cast<int>(truth_.axes.size());
    Eigen::MatrixXd dir = Eigen::MatrixXd::Zero(3, Count()), off = dir;
    const JointAxis& a = truth_.axes[k];
    const auto [e1, e2] = Across(a.direction);
    if (frame_) {
      dir.block<3, 3>(0, 0) = -Skew(a.direction);
    } else {
      dir.col(2 * static_cast<int>(k)) = e1;
      dir.col(2 * static_cast<int>(k) + 1) = e2;
    }
    const int points = frame_ ? 3 : 2 * n;
    if (intersecting_) {
      // A line through the shifted centre, turned: its offset at the foot of `at`.
      const double along = (at_ - a.point).dot(a.direction);
      const Eigen::Matrix3d across =
          Eigen::Matrix3d::Identity() - a.direction * a.direction.transpose();
      off = along * dir;
      off.block<3, 3>(0, points) += across;
    } else {
      off.col(points + 2 * static_cast<int>(k)) = e1;
      off.col(points + 2 * static_cast<int>(k) + 1) = e2;
    }
    return {dir, off};
  }

 private:
  JointAxes truth_;
  Eigen::Vector3d at_;
  bool frame_ = false, intersecting_ = false, coupled_ = false;
};

// What registration reports of one bone: its rotation and its centroid's displacement.
struct Measured {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d displacement;
};

// The whitened difference of two measurements of one bone (6 rows).
Eigen::Matrix<double, 6, 1> Whitened(const Measured& model, const Measured& truth, double wr,
                                     double wt) {
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = wr * RotationVectorFromMatrix(model.rotation * truth.rotation.transpose());
  r.tail<3>() = wt * (model.displacement - truth.displacement);
  return r;
}

// What one posture tells of a joint: both bones' measurements as functions of the axis
// parameters, the proximal bone's pose and the joint's coordinates, linearised at the truth.
class PostureModel {
 public:
  PostureModel(const PhantomTruth& truth, const TruthPosture& posture, Joint joint,
               const AxisParameters& params, double sigma_r, double sigma_t)
      : info_(InfoOf(joint)),
        params_(params),
        posture_(posture),
        q_(posture.coordinates[Index(joint)]),
        cp_(truth.centroids[Index(info_.parent)]),
        cd_(truth.centroids[Index(info_.child)]),
        wr_(std::sqrt(3.0) / sigma_r),
        wt_(std::sqrt(3.0) / sigma_t),
        g_(params.Count()),
        n_(6 + static_cast<int>(q_.size())),
        at_truth_(Measurements(Eigen::VectorXd::Zero(g_ + n_))) {}

  // How far the model's distal pose at the truth is from the phantom's (rad or mm).
  double Mismatch() const {
    const RigidTransform& child = posture_.poses[Index(info_.child)];
    return std::max(
        (at_truth_.second.rotation - child.rotation).cwiseAbs().maxCoeff(),
        (at_truth_.second.displacement - child.CentroidDisplacement(cd_)).cwiseAbs().maxCoeff());
  }

  // The posture's Fisher information of the axis parameters, its nuisances (the proximal
  // pose, the coordinates) eliminated by the Schur complement.
  Eigen::MatrixXd Information() const {
    constexpr double kStep = 1e-6;  // rad or mm; the residuals are smooth there
    Eigen::MatrixXd jac(12, g_ + n_);
    for (int c = 0; c < g_ + n_; ++c) {
      Eigen::VectorXd plus = Eigen::VectorXd::Zero(g_ + n_), minus = plus;
      plus[c] = kStep;
      minus[c] = -kStep;
      jac.col(c) = (Residual(plus) - Residual(minus)) / (2 * kStep);
    }
    const Eigen::MatrixXd jg = jac.leftCols(g_), jn = jac.rightCols(n_);
    const Eigen::MatrixXd gn = jg.transpose() * jn;
    return jg.transpose() * jg - gn * (jn.transpose() * jn).ldlt().solve(gn.transpose());
  }

 private:
  // Both bones' measurements for x = (axis parameters, proximal pose, coordinates).
  std::pair<Measured, Measured> Measurements(const Eigen::VectorXd& x) const {
    const RigidTransform& parent = posture_.poses[Index(info_.parent)];
    const JointAxes axes = params_.Apply(x.head(g_));
    const Eigen::Matrix3d rp = MatrixFromRotationVector(x.segment<3>(g_)) * parent.rotation;
    const Eigen::Vector3d dp = parent.CentroidDisplacement(cp_) + x.segment<3>(g_ + 3);
    const RigidTransform tp = RigidTransform::FromCentroidDisplacement(rp, dp, cp_);
    std::vector<double> coordinates = q_;
    for (size_t k = 0; k < q_.size(); ++k) coordinates[k] += x[g_ + 6 + static_cast<int>(k)];
    const RigidTransform td = tp * axes.Motion(coordinates);
    return {{rp, dp}, {td.rotation, td.CentroidDisplacement(cd_)}};
  }

  Eigen::Matrix<double, 12, 1> Residual(const Eigen::VectorXd& x) const {
    const auto m = Measurements(x);
    Eigen::Matrix<double, 12, 1> r;
    r.head<6>() = Whitened(m.first, at_truth_.first, wr_, wt_);
    r.tail<6>() = Whitened(m.second, at_truth_.second, wr_, wt_);
    return r;
  }

  const JointInfo& info_;
  const AxisParameters& params_;
  const TruthPosture& posture_;
  const std::vector<double>& q_;
  const Eigen::Vector3d cp_, cd_;
  const double wr_, wt_;
  const int g_, n_;
  const std::pair<Measured, Measured> at_truth_;
};

}  // namespace

JointBound JointAxisBound(const PhantomTruth& truth, Joint joint, double sigma_r, double sigma_t,
                          const Eigen::Vector3d& at) {
  const JointTruth& jt = truth.joints[Index(joint)];
  const AxisParameters params(jt.axes, at);
  JointBound bound;
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(params.Count(), params.Count());
  for (size_t j = 1; j < truth.postures.size(); ++j) {
    const PostureModel posture(truth, truth.postures[j], joint, params, sigma_r, sigma_t);
    bound.model_mismatch = std::max(bound.model_mismatch, posture.Mismatch());
    fisher += posture.Information();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(fisher);
  if (eig.eigenvalues().minCoeff() <= 1e-12 * eig.eigenvalues().maxCoeff()) return bound;
  const Eigen::MatrixXd covariance = fisher.inverse();
  for (size_t k = 0; k < jt.axes.axes.size(); ++k) {
    const auto [dir, off] = params.ErrorMaps(k);
    bound.axes.push_back({RadToDeg(std::sqrt((dir * covariance * dir.transpose()).trace())),
                          std::sqrt((off * covariance * off.transpose()).trace())});
  }
  return bound;
}

}  // namespace handkin
