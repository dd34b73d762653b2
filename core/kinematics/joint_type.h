// The eight joint types of the paper (Fig. 6), simplest first.
//
//   1a    hinge: one axis
//   2cia  hinge with coupled longitudinal rotation: two orthogonal intersecting axes (the
//         hinge and the bone's long axis), one coordinate q,
//         R = rot(a1, q) rot(a2, c q) with the coupling c fitted
//   2oia  two orthogonal intersecting axes (condyloid)
//   2ia   two oblique intersecting axes
//   2ona  two orthogonal non-intersecting axes (saddle)
//   2na   two oblique non-intersecting axes
//   3oia  three orthogonal intersecting axes (ball)
//   3ona  three orthogonal non-intersecting axes (saddle plus pivot)
//
// "Fewer axes are simpler than more, intersecting simpler than non-intersecting, orthogonal
// simpler than oblique": the enum order is that order, and model selection takes the first
// type that meets the limits.
//
// Each type is one entry, in its own file of core/kinematics/joint_types/ (hinge_1a.cc, ...,
// saddle_pivot_3ona.cc), that owns all of its rules: its geometry (axes, coordinates,
// orthogonality, intersection, coupling), how the fit parametrises its axes and where it
// starts, whether it is refined jointly, and how it is written to OpenSim. Code elsewhere asks
// InfoOf(type) for a property; it never tests for a particular type.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace handkin {

enum class JointType : uint8_t { k1a, k2cia, k2oia, k2ia, k2ona, k2na, k3oia, k3ona };
inline constexpr int kJointTypeCount = 8;

// How eq. 11's axes are parametrised for Ceres: orthogonal types keep their axes as the
// columns of one rotation (a unit quaternion on ceres::QuaternionManifold), so they stay
// exactly orthonormal; the others keep each axis on ceres::SphereManifold<3>.
enum class AxisParametrisation { kFreeAxes, kOrthonormalFrame };

// How the joint is written to an .osim model (core/export/osim_model.cc).
enum class OsimJoint {
  kPinJoint,     // a PinJoint about the one axis
  kCustomJoint,  // one CustomJoint whose rotation axes pass through the common point
  kJointChain,   // a one-axis CustomJoint per axis, link bodies in between
};

struct JointTypeInfo {
  JointType type;
  std::string_view name;          // "2oia"
  std::string_view display_name;  // "condyloid"
  int axes;                       // number of rotation axes
  int dof;                        // number of coordinates (2cia: 1)
  bool orthogonal;                // axes constrained to be mutually orthogonal
  bool intersecting;              // all axes pass through one point (eq. 14); else eq. 15
  bool coupled;                   // the second axis turns with c times the first's angle
  AxisParametrisation parametrisation;
  // The rotations alone do not decide the axes' frame: the fit always refines rotations and
  // positions jointly, from every start.
  bool frame_from_translations;
  OsimJoint osim;
  // Where the fit starts, from the principal directions of the measured rotation vectors
  // (the helical axes; e1 spreads most, then e2, then e3): each entry one start with `axes`
  // unit vectors.
  std::vector<std::vector<Eigen::Vector3d>> (*starts)(const Eigen::Matrix3d& principal);
};

std::span<const JointTypeInfo* const, kJointTypeCount> AllJointTypes();
const JointTypeInfo& InfoOf(JointType type);
std::string_view NameOf(JointType type);
std::optional<JointType> JointTypeFromName(std::string_view name);

}  // namespace handkin
