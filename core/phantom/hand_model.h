// The phantom's ground truth: the 19 bone shapes in the reference posture and a kinematic
// model of the 18 joints with anatomically placed axes.
//
// Axes pass through the heads of the proximal bones (CMC1 and IMC3-5 through the bases of
// the distal metacarpals), flexion axes run across the bone, positive flexion carries the
// distal bone palmar and positive abduction radial. By default the joints have the paper's
// intermediate structure (Fig. 7, middle): MCP1-5 `2oia`, CMC1 `2ona` (its axes 9 mm apart,
// one in the trapezium and one in the base of MC1, after Hollister et al. 1992), hinges
// elsewhere. Any joint may be given any of the eight types.
//
// The model is an immutable description (like a Pinocchio Model); BonePoses is the only
// computation and allocates nothing that outlives the call.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/geometry/triangle_mesh.h"
#include "core/hand/hand_frame.h"
#include "core/hand/topology.h"
#include "core/kinematics/forward_kinematics.h"
#include "core/kinematics/joint_axes.h"
#include "core/kinematics/motion_role.h"
#include "core/phantom/signed_distance.h"
#include "core/util/parallel.h"
#include "core/util/status.h"

namespace handkin {

struct BoneShape {
  Bone bone = Bone::kMC2;
  TriangleMesh mesh;  // mm, scanner frame of the reference posture
  SignedDistanceField sdf;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the solid
  double volume_mm3 = 0.0;
  Eigen::Vector3d long_axis = Eigen::Vector3d::UnitY();  // unit, proximal to distal
  Eigen::Vector3d proximal_end = Eigen::Vector3d::Zero();
  Eigen::Vector3d distal_end = Eigen::Vector3d::Zero();
  double length_mm = 0.0;
  double radius_mm = 0.0;  // median distance of the surface from the long axis
  double cortex_mm = 0.0;  // cortical thickness the phantom gives this bone
};

struct JointTruth {
  Joint joint = Joint::kMCP2;
  JointAxes axes;
  std::vector<MotionRole> roles;             // one per coordinate
  std::vector<std::array<double, 2>> range;  // [min, max] per coordinate, radians
};

// Where the phantom hand lies in the scanner (mm): near the isocentre, as in a hand coil.
Eigen::Vector3d HandPlacementCentre();

struct HandModelOptions {
  // The joint types, in Joint order. Default: the paper's intermediate structure.
  std::array<JointType, kJointCount> types = IntermediateStructure();
  // Grid spacing of the bones' signed distance fields (mm); finer is slower.
  double sdf_spacing_mm = 0.25;
  // Distance between the axes of non-intersecting types (mm); CMC1 uses its own 9 mm.
  double axis_offset_mm = 6.0;
  // Size of each bone relative to its mesh, in Bone order (a small hand's little finger:
  // PD5 at 0.7). A bone is scaled about its base, and the bones beyond it move with its head,
  // so that the joints stay closed.
  std::array<double, kBoneCount> bone_scale = Ones();

  static std::array<double, kBoneCount> Ones();

  static std::array<JointType, kJointCount> IntermediateStructure();
  bool IsValid(std::string* why) const;
};

class HandModel {
 public:
  // Loads the embedded meshes, places the hand near the scanner's origin, computes the bones'
  // distance fields (in parallel) and the joint axes.
  static StatusOr<HandModel> Build(const HandModelOptions& options, ParallelFor& parallel);

  const BoneShape& bone(Bone b) const { return bones_[Index(b)]; }
  const JointTruth& joint(Joint j) const { return joints_[Index(j)]; }
  const HandFrame& frame() const { return frame_; }

  // All coordinates zero: the reference posture.
  JointCoordinates ZeroCoordinates() const;

  // Every bone's motion from the reference posture, for the root (MC2) motion and the joint
  // coordinates: a child's pose is its parent's pose times the joint's motion.
  std::array<RigidTransform, kBoneCount> BonePoses(const RigidTransform& root,
                                                   const JointCoordinates& q) const;

 private:
  std::array<BoneShape, kBoneCount> bones_;
  std::array<JointTruth, kJointCount> joints_;
  HandFrame frame_;
};

}  // namespace handkin
