#include "core/mocap/segment_poses_json.h"

#include <nlohmann/json.hpp>

#include "core/io/json_geometry.h"
#include "core/io/pose_set_json.h"

namespace handkin {

nlohmann::json SegmentPosesJson(const SegmentPoses& p) {
  nlohmann::json segs = nlohmann::json::array();
  for (const SegmentFrame& s : p.segments) {
    const bool palm = s.bone == Bone::kMC4;
    segs.push_back({{"segment", palm ? std::string("PALM") : std::string(NameOf(s.bone))},
                    {"bones", palm ? nlohmann::json{"MC3", "MC4", "MC5"}
                                   : nlohmann::json{std::string(NameOf(s.bone))}},
                    {"origin_mm", handkin::ToJson(s.frame.translation)},
                    {"axes",
                     {{"x", handkin::ToJson(Eigen::Vector3d(s.frame.rotation.col(0)))},
                      {"y", handkin::ToJson(Eigen::Vector3d(s.frame.rotation.col(1)))},
                      {"z", handkin::ToJson(Eigen::Vector3d(s.frame.rotation.col(2)))}}}});
  }
  nlohmann::json poses = PoseSetJson(p.poses);
  return {{"reference_frame", p.reference_frame},
          {"postures", p.poses.postures()},
          {"segments", segs},
          {"skipped", p.skipped},
          {"poses", std::move(poses["poses"])}};
}

}  // namespace handkin
