#include "core/io/json_geometry.h"

#include <fmt/format.h>

#include <cmath>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

Status JsonError(const std::string& what) {
  return InvalidArgumentError("json-invalid", what);
}

}  // namespace

nlohmann::json ToJson(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

nlohmann::json ToJson(const Eigen::Matrix3d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

nlohmann::json ToJson(const Grid& g) {
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    m.push_back({g.index_to_scanner(r, 0), g.index_to_scanner(r, 1), g.index_to_scanner(r, 2),
                 g.index_to_scanner(r, 3)});
  }
  return {{"dims", g.dims}, {"spacing_mm", ToJson(g.Spacing())}, {"index_to_scanner", m}};
}

StatusOr<Eigen::Vector3d> Vector3FromJson(const nlohmann::json& j) {
  if (!j.is_array() || j.size() != 3) return JsonError("expected an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) return JsonError("expected an array of 3 numbers");
    v[i] = j[i].get<double>();
  }
  return v;
}

StatusOr<Eigen::Matrix3d> Matrix3FromJson(const nlohmann::json& j) {
  if (!j.is_array() || j.size() != 3) return JsonError("expected a 3x3 matrix (3 rows)");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d row, Vector3FromJson(j[r]));
    m.row(r) = row.transpose();
  }
  return m;
}

StatusOr<Grid> GridFromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("dims") || !j.contains("index_to_scanner")) {
    return JsonError("a grid needs dims and index_to_scanner");
  }
  Grid g;
  const auto& dims = j["dims"];
  if (!dims.is_array() || dims.size() != 3) return JsonError("grid dims must be 3 integers");
  for (int a = 0; a < 3; ++a) g.dims[a] = dims[a].get<int64_t>();
  const auto& m = j["index_to_scanner"];
  if (!m.is_array() || m.size() != 4) return JsonError("index_to_scanner must be 4x4");
  for (int r = 0; r < 4; ++r) {
    if (!m[r].is_array() || m[r].size() != 4) return JsonError("index_to_scanner must be 4x4");
    for (int c = 0; c < 4; ++c) g.index_to_scanner(r, c) = m[r][c].get<double>();
  }
  return g;
}

nlohmann::json BonePoseJson(const std::string& posture, Bone bone, const RigidTransform& motion,
                            const Eigen::Vector3d& centroid) {
  const Eigen::Vector4d q = QuaternionFromMatrix(motion.rotation);
  return {{"posture", posture},
          {"bone", std::string(NameOf(bone))},
          {"rotation", ToJson(motion.rotation)},
          {"quaternion", {q[0], q[1], q[2], q[3]}},
          {"translation_mm", ToJson(motion.CentroidDisplacement(centroid))},
          {"centroid_mm", ToJson(centroid)}};
}

StatusOr<RigidTransform> MotionFromBonePoseJson(const nlohmann::json& pose) {
  if (!pose.is_object() || !pose.contains("rotation") || !pose.contains("translation_mm") ||
      !pose.contains("centroid_mm")) {
    return JsonError("a bone pose needs rotation, translation_mm and centroid_mm");
  }
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Matrix3d r, Matrix3FromJson(pose["rotation"]));
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d t, Vector3FromJson(pose["translation_mm"]));
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d c, Vector3FromJson(pose["centroid_mm"]));
  if (!IsRotation(r, 1e-6)) return JsonError("a pose's rotation is not a rotation matrix");
  return RigidTransform::FromCentroidDisplacement(ProjectToRotation(r), t, c);
}

nlohmann::json BoneMeshesJson(const std::array<std::optional<TriangleMesh>, kBoneCount>& meshes) {
  nlohmann::json bones = nlohmann::json::array();
  for (const BoneInfo& b : AllBones()) {
    const std::optional<TriangleMesh>& m = meshes[Index(b.bone)];
    if (!m) continue;
    std::vector<double> vertices;
    vertices.reserve(3 * m->vertices.size());
    for (const Eigen::Vector3d& v : m->vertices)
      for (int k = 0; k < 3; ++k) vertices.push_back(std::round(v[k] * 1000) / 1000);
    std::vector<int32_t> triangles;
    triangles.reserve(3 * m->triangles.size());
    for (const auto& t : m->triangles) triangles.insert(triangles.end(), t.begin(), t.end());
    bones.push_back({{"bone", std::string(b.name)},
                     {"vertices_mm", std::move(vertices)},
                     {"triangles", std::move(triangles)}});
  }
  return {{"bones", std::move(bones)}};
}

}  // namespace handkin
