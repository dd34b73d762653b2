#include "core/fitting/chain_fit.h"

#include <ceres/ceres.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/rotation.h>

#include "core/fitting/rotation_jet.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

// One bone of the chain as the residual sees it.
struct ChainLink {
  JointAxes axes;       // the joint that moves this bone (unused for the base)
  int first_angle = 0;  // its coordinates' offset in the angle block
  double measured[9];   // the bone's measured rotation, row-major
  double centroid[3];   // reference posture
  double measured_centroid[3];
};

// Residuals, 6 per bone: the rotation vector of R_model^T R_measured in degrees and the
// centroid's position error in mm times deg_per_mm. Parameters: the base's angle-axis and
// translation (6), then every joint angle of the chain.
struct ChainResidual {
  std::vector<ChainLink> links;
  double deg_per_mm;

  template <typename T>
  bool operator()(T const* const* parameters, T* residual) const {
    const T* base = parameters[0];
    const T* q = parameters[1];
    T r[9], t[3] = {base[3], base[4], base[5]};
    ceres::AngleAxisToRotationMatrix(base, ceres::RowMajorAdapter3x3(r));
    for (size_t b = 0; b < links.size(); ++b) {
      const ChainLink& link = links[b];
      if (b > 0) Advance(link, q, r, t);
      Residual(link, r, t, residual + 6 * b);
    }
    return true;
  }

  // (r, t) <- (r, t) * M_joint(q): each axis a rotation about its line, x' = R (x - p) + p.
  template <typename T>
  static void Advance(const ChainLink& link, const T* q, T* r, T* t) {
    const JointTypeInfo& info = InfoOf(link.axes.type);
    for (int k = 0; k < info.axes; ++k) {
      const T angle = info.coupled && k == 1 ? T(link.axes.coupling) * q[link.first_angle]
                                             : q[link.first_angle + k];
      const JointAxis& axis = link.axes.axes[k];
      const T a[3] = {T(axis.direction[0]), T(axis.direction[1]), T(axis.direction[2])};
      T rk[9], nr[9];
      jet::Rot(a, angle, rk);
      T u[3];
      for (int i = 0; i < 3; ++i) {
        u[i] = T(axis.point[i]) - (rk[3 * i] * axis.point[0] + rk[3 * i + 1] * axis.point[1] +
                                   rk[3 * i + 2] * axis.point[2]);
      }
      for (int i = 0; i < 3; ++i)
        t[i] += r[3 * i] * u[0] + r[3 * i + 1] * u[1] + r[3 * i + 2] * u[2];
      jet::Multiply(r, rk, nr);
      for (int i = 0; i < 9; ++i) r[i] = nr[i];
    }
  }

  template <typename T>
  void Residual(const ChainLink& link, const T* r, const T* t, T* out) const {
    T m[9];  // R_model^T R_measured
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        m[3 * i + j] = r[i] * link.measured[j] + r[3 + i] * link.measured[3 + j] +
                       r[6 + i] * link.measured[6 + j];
      }
    }
    ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(static_cast<const T*>(m)), out);
    for (int i = 0; i < 3; ++i) out[i] *= T(180.0 / M_PI);
    for (int i = 0; i < 3; ++i) {
      const T moved = r[3 * i] * link.centroid[0] + r[3 * i + 1] * link.centroid[1] +
                      r[3 * i + 2] * link.centroid[2] + t[i];
      out[3 + i] = T(deg_per_mm) * (moved - link.measured_centroid[i]);
    }
  }
};

std::vector<double> PerJointAngles(const JointModel& m, const std::string& posture) {
  const JointTypeFitResult& s = m.selected();
  for (size_t r = 0; r < s.postures.size(); ++r) {
    if (s.postures[r] == posture && !s.angles[r].empty()) return s.angles[r];
  }
  return std::vector<double>(InfoOf(s.type).dof, 0.0);
}

std::optional<ChainPostureFit> FitPosture(const HandFit& model, const PoseSet& poses,
                                          const FingerChainFit& chain, const std::string& posture,
                                          const ChainFitOptions& o) {
  auto* residual = new ChainResidual{{}, o.deg_per_mm};
  std::vector<double> q;
  for (size_t b = 0; b < chain.bones.size(); ++b) {
    const BonePose* pose = poses.Find(posture, chain.bones[b]);
    if (!pose || pose->discarded) {
      delete residual;
      return std::nullopt;
    }
    ChainLink link;
    if (b > 0) {
      const JointModel& m = model.joints[Index(chain.joints[b - 1])];
      link.axes = m.selected().axes;
      link.first_angle = static_cast<int>(q.size());
      const std::vector<double> start = PerJointAngles(m, posture);
      q.insert(q.end(), start.begin(), start.end());
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) link.measured[3 * i + j] = pose->motion.rotation(i, j);
      link.centroid[i] = pose->centroid[i];
    }
    const Eigen::Vector3d moved = pose->motion * pose->centroid;
    for (int i = 0; i < 3; ++i) link.measured_centroid[i] = moved[i];
    residual->links.push_back(std::move(link));
  }
  // Start from the metacarpal's measured pose.
  const RigidTransform& start = poses.Find(posture, chain.bones[0])->motion;
  const Eigen::Vector3d aa = RotationVectorFromMatrix(start.rotation);
  std::vector<double> base = {
      aa[0], aa[1], aa[2], start.translation[0], start.translation[1], start.translation[2]};

  auto* cost = new ceres::DynamicAutoDiffCostFunction<ChainResidual, 8>(residual);
  cost->AddParameterBlock(6);
  cost->AddParameterBlock(static_cast<int>(q.size()));
  cost->SetNumResiduals(static_cast<int>(6 * chain.bones.size()));
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, base.data(), q.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = o.max_iterations;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  ChainPostureFit fit;
  fit.posture = posture;
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.base.rotation = MatrixFromRotationVector(Eigen::Vector3d(base[0], base[1], base[2]));
  fit.base.translation = Eigen::Vector3d(base[3], base[4], base[5]);
  const std::vector<ChainLink>& links = residual->links;
  for (size_t b = 1; b < links.size(); ++b) {
    const int dof = InfoOf(links[b].axes.type).dof;
    fit.angles.emplace_back(q.begin() + links[b].first_angle,
                            q.begin() + links[b].first_angle + dof);
  }
  // Residuals per bone, by forward kinematics along the chain.
  RigidTransform pose = fit.base;
  for (size_t b = 0; b < chain.bones.size(); ++b) {
    if (b > 0) pose = pose * links[b].axes.Motion(fit.angles[b - 1]);
    const BonePose* measured = poses.Find(posture, chain.bones[b]);
    fit.residuals.push_back(
        {chain.bones[b], RadToDeg(AngDist(pose.rotation, measured->motion.rotation)),
         (pose * measured->centroid - measured->motion * measured->centroid).norm()});
  }
  return fit;
}

}  // namespace

std::vector<FingerChainFit> FitFingerChains(const HandFit& model, const PoseSet& poses,
                                            const ChainFitOptions& options, ParallelFor& parallel) {
  std::vector<FingerChainFit> chains(5);
  parallel.Run(5, [&](int64_t i) {
    FingerChainFit& chain = chains[i];
    chain.finger = static_cast<int>(i) + 1;
    chain.bones = FingerBones(chain.finger);
    for (size_t b = 1; b < chain.bones.size(); ++b)
      chain.joints.push_back(*ParentJointOf(chain.bones[b]));
    for (Joint j : chain.joints) {
      if (!model.joints[Index(j)].fitted) {
        chain.joints.clear();
        return;
      }
    }
    double rot = 0, trans = 0;
    int n = 0;
    for (const std::string& posture : poses.postures()) {
      auto fit = FitPosture(model, poses, chain, posture, options);
      if (!fit) continue;
      for (const BoneResidual& r : fit->residuals) {
        rot += r.rot_deg;
        trans += r.trans_mm;
        ++n;
      }
      chain.postures.push_back(std::move(*fit));
    }
    if (n > 0) {
      chain.rot_mean_deg = rot / n;
      chain.trans_mean_mm = trans / n;
    }
  });
  std::erase_if(chains, [](const FingerChainFit& c) { return c.joints.empty(); });
  return chains;
}

}  // namespace handkin
