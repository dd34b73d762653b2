#include "core/phantom/truth_json.h"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/util/files.h"

namespace handkin {
namespace {

nlohmann::json JointJson(const JointInfo& info, const JointTruth& t) {
  nlohmann::json axes = nlohmann::json::array();
  for (const JointAxis& a : t.axes.axes) {
    axes.push_back({{"direction", ToJson(a.direction)}, {"point_mm", ToJson(a.point)}});
  }
  nlohmann::json coordinates = nlohmann::json::array();
  for (size_t k = 0; k < t.roles.size(); ++k) {
    coordinates.push_back({{"name", fmt::format("{}_{}", info.name, NameOf(t.roles[k]))},
                           {"role", std::string(NameOf(t.roles[k]))},
                           {"range_deg", {RadToDeg(t.range[k][0]), RadToDeg(t.range[k][1])}}});
  }
  const JointTypeInfo& type = InfoOf(t.axes.type);
  return {{"name", std::string(info.name)},
          {"parent", std::string(NameOf(info.parent))},
          {"child", std::string(NameOf(info.child))},
          {"type", std::string(type.name)},
          {"dof", type.dof},
          {"axes", axes},
          {"coupling", type.coupled ? nlohmann::json(t.axes.coupling) : nlohmann::json(nullptr)},
          {"coordinates", coordinates}};
}

StatusOr<JointTruth> JointFromJson(const nlohmann::json& j, Joint joint) {
  JointTruth t;
  t.joint = joint;
  const auto type = JointTypeFromName(j.at("type").get<std::string>());
  if (!type) return InvalidArgumentError("truth-invalid", "unknown joint type in truth file");
  t.axes.type = *type;
  for (const auto& a : j.at("axes")) {
    HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d d, Vector3FromJson(a.at("direction")));
    HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d p, Vector3FromJson(a.at("point_mm")));
    t.axes.axes.push_back({d, p});
  }
  if (!j.at("coupling").is_null()) t.axes.coupling = j.at("coupling").get<double>();
  for (const auto& c : j.at("coordinates")) {
    const auto role = MotionRoleFromName(c.at("role").get<std::string>());
    if (!role)
      return InvalidArgumentError("truth-invalid", "unknown coordinate role in truth file");
    t.roles.push_back(*role);
    t.range.push_back({DegToRad(c.at("range_deg")[0].get<double>()),
                       DegToRad(c.at("range_deg")[1].get<double>())});
  }
  return t;
}

}  // namespace

nlohmann::json PhantomTruthJson(const PhantomTruth& t) {
  nlohmann::json j;
  j["format"] = "handkin-phantom-truth";
  j["version"] = 1;
  j["seed"] = t.seed;
  j["hand"] = t.left_hand ? "left" : "right";
  j["voxel_mm"] = handkin::ToJson(t.voxel_mm);
  j["acquisition_voxel_mm"] = handkin::ToJson(t.acquisition_voxel_mm);
  j["reference_posture"] = t.postures.empty() ? "" : t.postures[0].name;
  nlohmann::json bones_json = nlohmann::json::array();
  for (Bone b : t.bones) {
    bones_json.push_back({{"name", std::string(NameOf(b))},
                          {"label", InfoOf(b).default_label},
                          {"centroid_mm", handkin::ToJson(t.centroids[Index(b)])},
                          {"volume_mm3", t.volumes_mm3[Index(b)]}});
  }
  j["bones"] = bones_json;
  nlohmann::json joints_json = nlohmann::json::array();
  for (const auto& info : AllJoints())
    joints_json.push_back(JointJson(info, t.joints[Index(info.joint)]));
  j["joints"] = joints_json;
  nlohmann::json postures_json = nlohmann::json::array();
  for (const TruthPosture& p : t.postures) {
    nlohmann::json angles = nlohmann::json::object();
    for (const auto& info : AllJoints()) {
      nlohmann::json q = nlohmann::json::array();
      for (double v : p.coordinates[Index(info.joint)]) q.push_back(RadToDeg(v));
      angles[std::string(info.name)] = q;
    }
    nlohmann::json poses = nlohmann::json::array();
    nlohmann::json voxels = nlohmann::json::object();
    for (Bone b : t.bones) {
      nlohmann::json pose = BonePoseJson(p.name, b, p.poses[Index(b)], t.centroids[Index(b)]);
      pose["translation_origin_mm"] = handkin::ToJson(p.poses[Index(b)].translation);
      poses.push_back(pose);
      voxels[std::string(NameOf(b))] = p.voxel_counts[Index(b)];
    }
    postures_json.push_back({{"name", p.name},
                             {"labels", p.labels_file},
                             {"image", p.image_file},
                             {"grid", handkin::ToJson(p.grid)},
                             {"joint_angles_deg", angles},
                             {"poses", poses},
                             {"voxels", voxels},
                             {"imperfections", p.imperfections}});
  }
  j["postures"] = postures_json;
  return j;
}

namespace {
// A voxel size: [x, y, z], or one number for an isotropic grid (truth files before 2026-12).
StatusOr<Eigen::Vector3d> SpacingFromJson(const nlohmann::json& j) {
  if (j.is_number()) return Eigen::Vector3d(Eigen::Vector3d::Constant(j.get<double>()));
  return Vector3FromJson(j);
}
}  // namespace

StatusOr<PhantomTruth> PhantomTruthFromJson(const nlohmann::json& j) {
  try {
    if (j.value("format", "") != "handkin-phantom-truth") {
      return InvalidArgumentError("truth-invalid", "not a handkin phantom truth file");
    }
    PhantomTruth t;
    t.seed = j.at("seed").get<uint64_t>();
    const std::string hand = j.value("hand", "right");  // older files: a right hand
    if (hand != "left" && hand != "right")
      return InvalidArgumentError("truth-invalid", "hand must be \"left\" or \"right\"");
    t.left_hand = hand == "left";
    HANDKIN_ASSIGN_OR_RETURN(t.voxel_mm, SpacingFromJson(j.at("voxel_mm")));
    HANDKIN_ASSIGN_OR_RETURN(t.acquisition_voxel_mm, SpacingFromJson(j.at("acquisition_voxel_mm")));
    t.centroids.fill(Eigen::Vector3d::Zero());
    for (const auto& b : j.at("bones")) {
      const auto bone = BoneFromName(b.at("name").get<std::string>());
      if (!bone) return InvalidArgumentError("truth-invalid", "unknown bone in truth file");
      t.bones.push_back(*bone);
      HANDKIN_ASSIGN_OR_RETURN(t.centroids[Index(*bone)], Vector3FromJson(b.at("centroid_mm")));
      t.volumes_mm3[Index(*bone)] = b.at("volume_mm3").get<double>();
    }
    for (const auto& jj : j.at("joints")) {
      const auto joint = JointFromName(jj.at("name").get<std::string>());
      if (!joint) return InvalidArgumentError("truth-invalid", "unknown joint in truth file");
      HANDKIN_ASSIGN_OR_RETURN(t.joints[Index(*joint)], JointFromJson(jj, *joint));
    }
    for (const auto& pj : j.at("postures")) {
      TruthPosture p;
      p.name = pj.at("name").get<std::string>();
      p.labels_file = pj.at("labels").get<std::string>();
      p.image_file = pj.at("image").get<std::string>();
      HANDKIN_ASSIGN_OR_RETURN(p.grid, GridFromJson(pj.at("grid")));
      for (const auto& info : AllJoints()) {
        for (const auto& v : pj.at("joint_angles_deg").at(std::string(info.name))) {
          p.coordinates[Index(info.joint)].push_back(DegToRad(v.get<double>()));
        }
      }
      for (const auto& pose : pj.at("poses")) {
        const auto bone = BoneFromName(pose.at("bone").get<std::string>());
        if (!bone) return InvalidArgumentError("truth-invalid", "unknown bone in a pose");
        HANDKIN_ASSIGN_OR_RETURN(p.poses[Index(*bone)], MotionFromBonePoseJson(pose));
      }
      for (const auto& [name, count] : pj.at("voxels").items()) {
        if (auto bone = BoneFromName(name)) p.voxel_counts[Index(*bone)] = count.get<int64_t>();
      }
      p.imperfections = pj.at("imperfections").get<std::vector<std::string>>();
      p.root = p.poses[Index(kRootBone)];
      t.postures.push_back(std::move(p));
    }
    return t;
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgumentError("truth-invalid", fmt::format("truth file: {}", e.what()));
  }
}

Status WritePhantomTruth(const PhantomTruth& truth, const std::string& path) {
  // Written aside and renamed, so a reader never sees half a file.
  if (Status s = WriteFileAtomically(path, PhantomTruthJson(truth).dump(1) + '\n'); !s.ok())
    return UnavailableError("phantom-write-failed", s.message());
  return Status::Ok();
}

StatusOr<PhantomTruth> ReadPhantomTruth(const std::string& path) {
  std::ifstream f(path);
  if (!f) return NotFoundError("truth-unreadable", fmt::format("cannot open {}", path));
  nlohmann::json j = nlohmann::json::parse(f, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded())
    return InvalidArgumentError("truth-invalid", fmt::format("{} is not JSON", path));
  return PhantomTruthFromJson(j);
}

}  // namespace handkin
