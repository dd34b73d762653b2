// The OpenSim 4 model of a fitted hand (Section III-E; docs/design.md's OpenSim semantics): what
// the .osim bundle carries next to its Geometry folder.
//
// Frames. Every bone is a Body whose frame has its origin at the bone's centroid in the
// reference posture and the model's hand-frame axes: x radial, y distal, z = x cross y (the
// same orientation as the model JSON's "in_parent" figures). Ground is MC2's frame (or, for a
// model without MC2, the first bone's), and MC2 is welded to it - as is any bone whose parent
// bone is not in the model - so the reference posture is the model's default pose (all
// coordinates 0).
// Metres and radians throughout.
//
// Joints, one file's worth of rules:
//   not fitted   WeldJoint holding the reference posture
//   1a           PinJoint; its frames' common Z axis is the hinge axis
//   2cia, 2oia, 2ia, 3oia   one CustomJoint at the axes' common point, its rotation
//                TransformAxes the fitted axes in the parent's axes (body-fixed, as fitted);
//                unused rotation slots get non-colinear axes with Constant 0; 2cia drives
//                its second axis with LinearFunction(coupling, 0) of the one coordinate
//   2ona, 2na, 3ona   axes that do not meet: one CustomJoint per axis, at that axis's point,
//                with massless-in-practice link bodies ("<JOINT>_link1", ...) between them
// PhysicalOffsetFrames place every joint on its parent and child. Coordinates are named as in
// the model JSON (<JOINT>_<motion>), default 0, unlocked, unclamped, with the fitted range of
// motion (a range narrower than 2 degrees is widened to +-1 degree so the slider moves).
#pragma once

#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>

#include "core/export/mass_properties.h"
#include "core/geometry/rigid_transform.h"
#include "core/hand/topology.h"
#include "core/io/model_json.h"
#include "core/util/status.h"

namespace handkin {

struct OsimBodyInput {
  // From the reference posture's segmentation. Absent: a placeholder of 1 g (OpenSim needs a
  // positive mass), said so in the body's comment.
  std::optional<MassProperties> mass;
  // The mesh file as the model names it ("MC2.vtp", looked up in Geometry/); empty: none.
  std::string mesh_file;
};

struct OsimModelOptions {
  std::string name = "handkin_hand";
  std::string credits;  // written into <credits>
  std::array<OsimBodyInput, kBoneCount> bodies;
};

// The bone's Body frame in the scanner frame of the reference posture (mm), as above.
RigidTransform OsimBodyFrame(const ModelKinematics& model, Bone bone);

// The .osim document (the model read with KinematicsOf, core/fitting/model.h). Bones without
// a centroid in the model are left out. kInvalidArgument "model-invalid" for a model without
// bones, "model-degenerate" for a joint whose axes are parallel (OpenSim cannot load it).
StatusOr<std::string> OsimModelXml(const ModelKinematics& model, const OsimModelOptions& options);
// The checks OsimModelXml makes before writing ("model-invalid", "model-degenerate"), for a
// caller with expensive work to do first (the bundle's meshes).
Status CheckExportable(const ModelKinematics& model);

}  // namespace handkin
