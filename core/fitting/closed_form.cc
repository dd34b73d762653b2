#include "core/fitting/closed_form.h"

#include <Eigen/SVD>

#include "core/fitting/joint_fit.h"

namespace handkin {
namespace {

// The stacked system sqrt(w_t) (R_j - I) x = -sqrt(w_t) T_j, with T_j = c_d + t_rj - R_j c_d.
void Stack(const JointObservations& obs, Eigen::MatrixXd& a, Eigen::VectorXd& b) {
  const int n = static_cast<int>(obs.rows.size());
  a.resize(3 * n, 3);
  b.resize(3 * n);
  for (int j = 0; j < n; ++j) {
    const JointObservation& row = obs.rows[j];
    const double s = std::sqrt(row.w_t);
    const Eigen::Vector3d t =
        obs.child_centroid + row.displacement - row.rotation * obs.child_centroid;
    a.block<3, 3>(3 * j, 0) = s * (row.rotation - Eigen::Matrix3d::Identity());
    b.segment<3>(3 * j) = -s * t;
  }
}

}  // namespace

JointAxis SaraAxis(const JointObservations& obs) {
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  Stack(obs, a, b);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::Vector3d direction = svd.matrixV().col(2);
  // The least-squares point with the unresolved direction left out, then moved along the axis
  // to the point nearest the joint.
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int k = 0; k < 2; ++k) {
    x += svd.matrixV().col(k) * (svd.matrixU().col(k).dot(b) / svd.singularValues()[k]);
  }
  const Eigen::Vector3d j0 = JointReferencePoint(obs);
  x += direction * direction.dot(j0 - x);
  return {direction, x};
}

Eigen::Vector3d ScoreCentre(const JointObservations& obs) {
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  Stack(obs, a, b);
  return a.colPivHouseholderQr().solve(b);
}

}  // namespace handkin
