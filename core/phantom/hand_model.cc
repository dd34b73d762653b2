#include "core/phantom/hand_model.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>

#include "core/geometry/rotation.h"
#include "core/phantom/bone_meshes.h"

namespace handkin {
namespace {

constexpr double kDeg = 0.017453292519943295;

// Cortical thickness by bone kind: thinner in small bones (paper Section II-A).
double CortexOf(BoneKind kind) {
  switch (kind) {
    case BoneKind::kMetacarpal: return 1.1;
    case BoneKind::kProximalPhalanx: return 0.9;
    case BoneKind::kMiddlePhalanx: return 0.7;
    case BoneKind::kDistalPhalanx: return 0.55;
  }
  return 0.8;
}

Eigen::Vector3d Perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& axis) {
  return (v - v.dot(axis) * axis).normalized();
}

// The bone's distance field and the solid's volume and centroid, from its mesh.
void BuildField(BoneShape& s, double sdf_spacing) {
  // The margin covers the widest band the phantom samples (tendons, soft tissue edges).
  s.sdf = SignedDistanceField::FromMesh(s.mesh, sdf_spacing, 3.0);
  // The phantom's bone is the field's inside; the divergence theorem on the mesh would be
  // misled by PD5's inward-facing patch.
  s.volume_mm3 = s.sdf.InsideVolume();
  s.centroid = s.sdf.InsideCentroid();
}

StatusOr<BoneShape> LoadShape(Bone b, const Eigen::Vector3d& shift, double sdf_spacing) {
  BoneShape s;
  s.bone = b;
  HANDKIN_ASSIGN_OR_RETURN(s.mesh, LoadBoneMesh(b));
  s.mesh.Transform(Eigen::Matrix3d::Identity(), shift);
  s.cortex_mm = CortexOf(InfoOf(b).kind);
  BuildField(s, sdf_spacing);
  return s;
}

// Principal axis and extent of a bone; oriented later, when its neighbours are known.
void MeasureShape(BoneShape& s, const Eigen::Vector3d& distal_hint) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& v : s.mesh.vertices) cov += (v - s.centroid) * (v - s.centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d axis = eig.eigenvectors().col(2);
  if (axis.dot(distal_hint) < 0) axis = -axis;
  s.long_axis = axis;
  double tmin = 1e9, tmax = -1e9;
  std::vector<double> radial;
  radial.reserve(s.mesh.vertices.size());
  for (const auto& v : s.mesh.vertices) {
    const double t = (v - s.centroid).dot(axis);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    radial.push_back((v - s.centroid - t * axis).norm());
  }
  std::nth_element(radial.begin(), radial.begin() + radial.size() / 2, radial.end());
  s.radius_mm = radial[radial.size() / 2];
  s.proximal_end = s.centroid + tmin * axis;
  s.distal_end = s.centroid + tmax * axis;
  s.length_mm = tmax - tmin;
}

// The centre of curvature of a bone's head, in the plane in which the joint flexes: on the
// long axis, half the head's dorsal-palmar thickness back from its tip, and centred across
// the head.
Eigen::Vector3d HeadCentre(const BoneShape& s, const Eigen::Vector3d& palmar) {
  const Eigen::Vector3d l = s.long_axis;
  const Eigen::Vector3d n = Perpendicular(palmar, l);
  const Eigen::Vector3d w = l.cross(n);
  const double tip = (s.distal_end - s.centroid).dot(l);
  double nmin = 1e9, nmax = -1e9, wmin = 1e9, wmax = -1e9;
  for (const auto& v : s.mesh.vertices) {
    const Eigen::Vector3d d = v - s.centroid;
    if (d.dot(l) < tip - 0.2 * s.length_mm) continue;
    nmin = std::min(nmin, d.dot(n));
    nmax = std::max(nmax, d.dot(n));
    wmin = std::min(wmin, d.dot(w));
    wmax = std::max(wmax, d.dot(w));
  }
  const double thickness = nmax - nmin;
  return s.centroid + (tip - 0.5 * thickness) * l + 0.5 * (nmin + nmax) * n +
         0.5 * (wmin + wmax) * w;
}

// The anatomy a joint's axes are built from: the flexion axis, the abduction axis, the long
// axis, a centre and the spacing of non-intersecting axes, and the range of each role.
struct JointAnatomy {
  Eigen::Vector3d flexion, abduction, longitudinal, centre;
  double offset_mm;
  std::array<std::array<double, 2>, 3> range;  // by MotionRole, degrees
  // Roles of the first two axes (CMC1 and the fingers differ).
  MotionRole first = MotionRole::kFlexion, second = MotionRole::kAbduction;
};

std::array<double, 2> FlexionRange(const JointInfo& j) {
  switch (j.kind) {
    case JointKind::kMCP: {
      static constexpr std::array<std::array<double, 2>, 6> kMcp = {
          {{0, 0}, {-10, 60}, {-30, 80}, {-33, 86}, {-43, 84}, {-52, 95}}};
      return kMcp[j.finger];
    }
    case JointKind::kPIP: return {-10, 105};
    case JointKind::kDIP: return {-15, 80};
    case JointKind::kIP: return {-20, 80};
    case JointKind::kCMC: return {-15, 40};
    case JointKind::kIMC: {
      static constexpr std::array<std::array<double, 2>, 6> kImc = {
          {{0, 0}, {0, 0}, {0, 0}, {-2, 5}, {-4, 10}, {-5, 18}}};
      return kImc[j.finger];
    }
  }
  return {-10, 10};
}

std::array<double, 2> AbductionRange(const JointInfo& j) {
  if (j.kind == JointKind::kMCP) {
    // Side-to-side ranges of Section III-D: 59, 43, 44, 54 degrees for fingers 2-5.
    static constexpr std::array<std::array<double, 2>, 6> kMcp = {
        {{0, 0}, {-10, 15}, {-29, 30}, {-21, 22}, {-22, 22}, {-27, 27}}};
    return kMcp[j.finger];
  }
  if (j.kind == JointKind::kCMC) return {-10, 45};
  return {-10, 10};
}

// The axes of `type` from a joint's anatomy. Orthogonal types use an exactly orthonormal
// frame; oblique ones tilt the second axis 25 degrees toward the first; non-intersecting ones
// spread the axes along their common normals.
JointTruth AxesOfType(Joint joint, JointType type, const JointAnatomy& a) {
  const JointTypeInfo& info = InfoOf(type);
  JointTruth t;
  t.joint = joint;
  t.axes.type = type;
  const Eigen::Vector3d f = a.flexion.normalized();
  const Eigen::Vector3d b = Perpendicular(a.abduction, f);
  Eigen::Vector3d l = f.cross(b);
  if (l.dot(a.longitudinal) < 0) l = -l;
  const Eigen::Vector3d second =
      info.orthogonal || info.coupled
          ? b
          : (std::cos(25 * kDeg) * b + std::sin(25 * kDeg) * f).normalized();
  const double e = a.offset_mm;
  auto role_range = [&](MotionRole r) {
    const auto& deg = a.range[static_cast<int>(r)];
    return std::array<double, 2>{deg[0] * kDeg, deg[1] * kDeg};
  };
  auto add = [&](const Eigen::Vector3d& dir, const Eigen::Vector3d& point) {
    t.axes.axes.push_back({dir, point});
  };

  if (info.axes == 1) {
    add(f, a.centre);
  } else if (info.coupled) {
    add(f, a.centre);
    add(l, a.centre);
    t.axes.coupling = 0.15;  // 0.15 degrees of longitudinal rotation per degree of flexion
  } else if (info.intersecting) {
    add(f, a.centre);
    add(second, a.centre);
    if (info.axes == 3) add(l, a.centre);
  } else {
    // Axes 1 and 2 are e apart along their common normal (~l); axis 3 (3ona) sits 2 mm off
    // axis 2 in both other directions, so no two axes meet.
    const Eigen::Vector3d p1 = a.centre - 0.5 * e * l;
    const Eigen::Vector3d p2 = a.centre + 0.5 * e * l;
    add(f, p1);
    add(second, p2);
    if (info.axes == 3) add(l, p2 + 2.0 * f + 2.0 * b);
  }
  t.roles.push_back(a.first);
  if (info.dof >= 2) t.roles.push_back(a.second);
  if (info.dof >= 3) t.roles.push_back(MotionRole::kRotation);
  for (MotionRole r : t.roles) t.range.push_back(role_range(r));
  return t;
}

// The bones beyond `b`'s head: its finger's more distal bones (metacarpals that hang off
// another in the tree, through CMC or IMC joints, sit beside it and are not beyond).
void CollectDistal(Bone b, std::vector<Bone>& out) {
  for (Joint j : ChildJointsOf(b)) {
    const JointKind kind = InfoOf(j).kind;
    if (kind == JointKind::kCMC || kind == JointKind::kIMC) continue;
    out.push_back(InfoOf(j).child);
    CollectDistal(InfoOf(j).child, out);
  }
}

// Applies options.bone_scale: each scaled bone about its base (its proximal end), the bones
// beyond its head shifted with it, then the changed bones' fields and measures rebuilt.
void ScaleBones(const HandModelOptions& options, std::array<BoneShape, kBoneCount>& bones,
                ParallelFor& parallel) {
  std::array<bool, kBoneCount> changed{};
  for (int i = 0; i < kBoneCount; ++i) {
    const double s = options.bone_scale[i];
    if (s == 1.0) continue;
    BoneShape& shape = bones[i];
    const Eigen::Vector3d base = shape.proximal_end;
    const Eigen::Vector3d head_shift = (s - 1.0) * (shape.distal_end - shape.proximal_end);
    shape.mesh.Transform(s * Eigen::Matrix3d::Identity(), (1.0 - s) * base);
    changed[i] = true;
    std::vector<Bone> beyond;
    CollectDistal(static_cast<Bone>(i), beyond);
    for (Bone d : beyond) {
      bones[Index(d)].mesh.Transform(Eigen::Matrix3d::Identity(), head_shift);
      changed[Index(d)] = true;
    }
  }
  parallel.Run(kBoneCount, [&](int64_t i) {
    if (!changed[i]) return;
    BoneShape& s = bones[i];
    BuildField(s, options.sdf_spacing_mm);
    const Eigen::Vector3d distal = s.long_axis;  // already oriented; scaling keeps it
    MeasureShape(s, distal);
  });
}

}  // namespace

Eigen::Vector3d HandPlacementCentre() {
  return {4.0, -12.0, 18.0};
}

std::array<JointType, kJointCount> HandModelOptions::IntermediateStructure() {
  std::array<JointType, kJointCount> types;
  types.fill(JointType::k1a);
  for (Joint j : {Joint::kMCP1, Joint::kMCP2, Joint::kMCP3, Joint::kMCP4, Joint::kMCP5}) {
    types[Index(j)] = JointType::k2oia;
  }
  types[Index(Joint::kCMC1)] = JointType::k2ona;
  return types;
}

std::array<double, kBoneCount> HandModelOptions::Ones() {
  std::array<double, kBoneCount> ones;
  ones.fill(1.0);
  return ones;
}

bool HandModelOptions::IsValid(std::string* why) const {
  for (const auto& b : AllBones()) {
    const double s = bone_scale[Index(b.bone)];
    if (!(s >= 0.3 && s <= 3.0)) {
      *why = fmt::format("the scale {} of {} must lie in [0.3, 3]", s, b.name);
      return false;
    }
  }
  if (!(sdf_spacing_mm >= 0.05 && sdf_spacing_mm <= 2.0)) {
    *why = fmt::format("sdf_spacing_mm = {} must lie in [0.05, 2]", sdf_spacing_mm);
    return false;
  }
  if (!(axis_offset_mm > 0.5 && axis_offset_mm < 30)) {
    *why = fmt::format("axis_offset_mm = {} must lie in (0.5, 30)", axis_offset_mm);
    return false;
  }
  return true;
}

StatusOr<HandModel> HandModel::Build(const HandModelOptions& options, ParallelFor& parallel) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("phantom-options-invalid", why);

  // Place the assembled hand near the scanner's origin.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& b : AllBones()) {
    HANDKIN_ASSIGN_OR_RETURN(const TriangleMesh m, LoadBoneMesh(b.bone));
    lo = lo.cwiseMin(m.BoundsMin());
    hi = hi.cwiseMax(m.BoundsMax());
  }
  const Eigen::Vector3d shift = HandPlacementCentre() - 0.5 * (lo + hi);

  HandModel model;
  std::array<Status, kBoneCount> errors;
  parallel.Run(kBoneCount, [&](int64_t i) {
    auto shape = LoadShape(static_cast<Bone>(i), shift, options.sdf_spacing_mm);
    if (shape.ok()) {
      model.bones_[i] = std::move(*shape);
    } else {
      errors[i] = shape.status();
    }
  });
  for (const Status& s : errors) HANDKIN_RETURN_IF_ERROR(s);

  // Orient each bone's long axis toward its child (distal phalanges: away from the parent).
  for (auto& s : model.bones_) {
    const auto children = ChildJointsOf(s.bone);
    Eigen::Vector3d hint;
    if (!children.empty()) {
      hint = model.bones_[Index(InfoOf(children.back()).child)].centroid - s.centroid;
    } else {
      hint = s.centroid - model.bones_[Index(InfoOf(*ParentJointOf(s.bone)).parent)].centroid;
    }
    MeasureShape(s, hint);
  }
  // MC2's children include MC1 and MC3; its own distal direction is toward PP2.
  MeasureShape(model.bones_[Index(Bone::kMC2)],
               model.bone(Bone::kPP2).centroid - model.bone(Bone::kMC2).centroid);
  MeasureShape(model.bones_[Index(Bone::kMC3)],
               model.bone(Bone::kPP3).centroid - model.bone(Bone::kMC3).centroid);
  MeasureShape(model.bones_[Index(Bone::kMC4)],
               model.bone(Bone::kPP4).centroid - model.bone(Bone::kMC4).centroid);

  ScaleBones(options, model.bones_, parallel);

  // The hand's own frame, from the four finger metacarpals and the thumb.
  HandFrame& fr = model.frame_;
  fr.distal = Eigen::Vector3d::Zero();
  for (Bone b : {Bone::kMC2, Bone::kMC3, Bone::kMC4, Bone::kMC5})
    fr.distal += model.bone(b).long_axis;
  fr.distal.normalize();
  const Eigen::Vector3d radial0 = model.bone(Bone::kMC2).centroid - model.bone(Bone::kMC5).centroid;
  fr.palmar = fr.distal.cross(radial0).normalized();
  Eigen::Vector3d palm_centre = Eigen::Vector3d::Zero();
  for (Bone b : {Bone::kMC2, Bone::kMC3, Bone::kMC4, Bone::kMC5})
    palm_centre += model.bone(b).centroid / 4;
  if (fr.palmar.dot(model.bone(Bone::kMC1).centroid - palm_centre) < 0) fr.palmar = -fr.palmar;
  // A right hand: (distal, palmar, radial) is right-handed.
  fr.radial = fr.distal.cross(fr.palmar);
  if (fr.radial.dot(radial0) < 0) {
    return InternalError("the bone meshes are not a right hand (thumb on the ulnar side)");
  }

  for (const auto& info : AllJoints()) {
    const BoneShape& parent = model.bone(info.parent);
    const BoneShape& child = model.bone(info.child);
    JointAnatomy a;
    a.offset_mm = options.axis_offset_mm;
    a.range = {FlexionRange(info), AbductionRange(info), std::array<double, 2>{-10, 10}};
    // Which way is palmar for this joint: the thumb flexes toward the palm's centre.
    Eigen::Vector3d palmar = fr.palmar;
    if (info.finger == 1) palmar = palm_centre - child.centroid;

    if (info.kind == JointKind::kCMC) {
      // Saddle of the trapeziometacarpal joint: flexion-extension axis in the trapezium,
      // abduction-adduction axis in the base of MC1 (Hollister et al. 1992).
      const Eigen::Vector3d l = child.long_axis;
      a.longitudinal = l;
      a.flexion = l.cross(Perpendicular(palm_centre - child.centroid, l));
      a.abduction = l.cross(Perpendicular(fr.palmar, l));
      a.centre = child.proximal_end - 1.5 * l;
      a.offset_mm = 9.0;
    } else if (info.kind == JointKind::kIMC) {
      // Palm arching: the metacarpal base turns about an oblique axis, mostly flexing.
      const Eigen::Vector3d l = child.long_axis;
      const Eigen::Vector3d flex = l.cross(Perpendicular(fr.palmar, l));
      a.longitudinal = l;
      a.flexion = (0.8 * flex + 0.6 * l).normalized();
      a.abduction = Perpendicular(fr.palmar, l);
      a.centre = child.proximal_end + 0.3 * (parent.proximal_end - child.proximal_end) + 3.0 * l;
    } else {
      const Eigen::Vector3d l = parent.long_axis;
      const Eigen::Vector3d n = Perpendicular(palmar, l);
      a.longitudinal = l;
      a.flexion = l.cross(n);  // positive flexion carries the distal bone toward n
      // Positive abduction carries the distal bone radially (for the thumb: away from the
      // index finger's side of the palm).
      a.abduction = n;
      if (n.cross(l).dot(fr.radial) < 0) a.abduction = -n;
      a.centre = HeadCentre(parent, palmar);
    }
    model.joints_[Index(info.joint)] = AxesOfType(info.joint, options.types[Index(info.joint)], a);
  }
  return model;
}

JointCoordinates HandModel::ZeroCoordinates() const {
  JointCoordinates q;
  for (int j = 0; j < kJointCount; ++j) q[j].assign(joints_[j].roles.size(), 0.0);
  return q;
}

std::array<RigidTransform, kBoneCount> HandModel::BonePoses(const RigidTransform& root,
                                                            const JointCoordinates& q) const {
  std::array<JointAxes, kJointCount> axes;
  for (int j = 0; j < kJointCount; ++j) axes[j] = joints_[j].axes;
  return ForwardKinematics(axes, root, q);
}

}  // namespace handkin
