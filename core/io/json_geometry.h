// JSON for core's geometric values, in the shapes of docs/design.md (millimetres, degrees in
// angles, quaternions as w, x, y, z). Shared by the command line, the phantom's truth file
// and the HTTP API.
#pragma once

#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/geometry/rigid_transform.h"
#include "core/geometry/triangle_mesh.h"
#include "core/hand/topology.h"
#include "core/util/status.h"
#include "core/volume/grid.h"

namespace handkin {

nlohmann::json ToJson(const Eigen::Vector3d& v);
nlohmann::json ToJson(const Eigen::Matrix3d& m);  // rows
nlohmann::json ToJson(const Grid& g);             // {"dims", "spacing_mm", "index_to_scanner"}

StatusOr<Eigen::Vector3d> Vector3FromJson(const nlohmann::json& j);
StatusOr<Eigen::Matrix3d> Matrix3FromJson(const nlohmann::json& j);
StatusOr<Grid> GridFromJson(const nlohmann::json& j);

// docs/design.md's bone pose: {"posture", "bone", "rotation", "quaternion", "translation_mm",
// "centroid_mm"}; translation_mm is the centroid's displacement (eq. 4).
nlohmann::json BonePoseJson(const std::string& posture, Bone bone, const RigidTransform& motion,
                            const Eigen::Vector3d& centroid);
// The motion back from a bone pose's rotation, translation_mm and centroid_mm.
StatusOr<RigidTransform> MotionFromBonePoseJson(const nlohmann::json& pose);

// The model viewer's bone surfaces: {"bones": [{"bone": "MC2", "vertices_mm": [x, y, z, ...],
// "triangles": [a, b, c, ...]}]}, flat arrays (what WebGL buffers take), coordinates to the
// micrometre; bones without a mesh are left out.
nlohmann::json BoneMeshesJson(const std::array<std::optional<TriangleMesh>, kBoneCount>& meshes);

}  // namespace handkin
