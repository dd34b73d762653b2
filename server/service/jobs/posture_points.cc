#include "server/service/jobs/posture_points.h"

#include <spdlog/spdlog.h>

#include "server/store/point_store.h"
#include "server/store/posture_store.h"
#include "server/store/sha256.h"

namespace handkin {

StatusOr<std::vector<PostureFiles>> PosturesOf(SqliteBackend& backend, Database& db,
                                               const std::string& hand) {
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> postures, PostureStore(db).WithLabels(hand));
  std::vector<PostureFiles> out;
  for (const Posture& p : postures) {
    const std::string& labels = p.labels->sha256;
    const std::string image = p.image ? p.image->sha256 : "";
    // The mapping decides which voxels are which bone: it is part of the points' name.
    const std::string labels_key =
        p.label_mapping ? labels + "." + Sha256::Of(*p.label_mapping).substr(0, 12) : labels;
    out.push_back({p.name, backend.FilePath(labels), image.empty() ? "" : backend.FilePath(image),
                   p.label_mapping, PointSetPath(backend.data_dir(), labels_key, image), labels,
                   image});
  }
  return out;
}

StatusOr<std::vector<PostureFiles>> ImagePosturesOf(SqliteBackend& backend, Database& db,
                                                    const std::string& hand) {
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> postures, PostureStore(db).ImageOnly(hand));
  std::vector<PostureFiles> out;
  for (const Posture& p : postures) {
    PostureFiles f;
    f.name = p.name;
    f.image = backend.FilePath(p.image->sha256);
    f.image_sha256 = p.image->sha256;
    out.push_back(std::move(f));
  }
  return out;
}

StatusOr<bool> PostureFiles::StillStored(Database& db, const std::string& hand) const {
  const StatusOr<Posture> now = PostureStore(db).Get(hand, name);
  if (!now.ok()) {
    if (now.status().code() == StatusCode::kNotFound) return false;
    return now.status();
  }
  return (now->labels ? now->labels->sha256 : std::string()) == labels_sha256 &&
         (now->image ? now->image->sha256 : std::string()) == image_sha256 &&
         now->label_mapping == mapping;
}

StatusOr<LabelReadOptions> LabelReadOptionsOf(const PostureFiles& p, const VolumeLimits& limits) {
  LabelReadOptions read;
  read.require_all_bones = false;
  read.limits = limits;
  if (p.mapping) {
    HANDKIN_ASSIGN_OR_RETURN(const LabelSpec spec, LabelSpec::Parse(*p.mapping));
    read.Use(spec);
  }
  return read;
}

StatusOr<std::vector<BonePoints>> PointsOf(const PostureFiles& p, const VolumeLimits& limits,
                                           ParallelFor& pool) {
  if (auto stored = ReadPointSets(p.points); stored.ok()) return stored;
  HANDKIN_ASSIGN_OR_RETURN(const LabelReadOptions read, LabelReadOptionsOf(p, limits));
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> points,
                           ReadBonePoints(p.labels, p.image, read, {}, pool));
  if (Status s = WritePointSets(p.points, points); !s.ok())
    spdlog::warn("cannot store points: {}", s.ToString());
  return points;
}

}  // namespace handkin
