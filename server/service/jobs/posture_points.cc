#include "server/service/jobs/posture_points.h"

#include <spdlog/spdlog.h>

#include "server/store/point_store.h"
#include "server/store/sha256.h"

namespace handkin {

StatusOr<std::vector<PostureFiles>> PosturesOf(SqliteBackend& backend, Database& db,
                                               const std::string& hand) {
  Statement s = db.Prepare(
      "SELECT name, labels_sha256, image_sha256, label_mapping FROM postures "
      "WHERE hand_id = ? AND labels_sha256 IS NOT NULL ORDER BY name");
  s.Bind(1, hand);
  std::vector<PostureFiles> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    const std::optional<std::string> mapping = s.OptionalText(3);
    // The mapping decides which voxels are which bone: it is part of the points' name.
    const std::string labels_key =
        mapping ? s.Text(1) + "." + Sha256::Of(*mapping).substr(0, 12) : s.Text(1);
    out.push_back({s.Text(0), backend.FilePath(s.Text(1)),
                   s.IsNull(2) ? "" : backend.FilePath(s.Text(2)), mapping,
                   PointSetPath(backend.data_dir(), labels_key, s.IsNull(2) ? "" : s.Text(2))});
  }
  return out;
}

StatusOr<std::vector<BonePoints>> PointsOf(const PostureFiles& p, const VolumeLimits& limits,
                                           ParallelFor& pool) {
  if (auto stored = ReadPointSets(p.points); stored.ok()) return stored;
  LabelReadOptions read;
  read.require_all_bones = false;
  read.limits = limits;
  if (p.mapping) {
    HANDKIN_ASSIGN_OR_RETURN(read.mapping, LabelMapping::Parse(*p.mapping));
  }
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> points,
                           ReadBonePoints(p.labels, p.image, read, {}, pool));
  if (Status s = WritePointSets(p.points, points); !s.ok())
    spdlog::warn("cannot store points: {}", s.ToString());
  return points;
}

}  // namespace handkin
