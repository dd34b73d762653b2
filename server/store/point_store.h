// Bone point sets on disk (docs/design.md's ingest: "store the point sets"), one file per pair of
// label map and image, named by their content hashes, so a posture's points are extracted
// once - by the ingest job after its upload - and reused by every registration.
#pragma once

#include <string>
#include <vector>

#include "core/registration/bone_points.h"
#include "core/util/status.h"

namespace handkin {

// data/points/<labels sha256>-<image sha256 or "mask">.pts
std::string PointSetPath(const std::string& data_dir, const std::string& labels_sha256,
                         const std::string& image_sha256);

// Written aside and renamed, so a reader sees the whole file or none.
Status WritePointSets(const std::string& path, const std::vector<BonePoints>& bones);
// kNotFound "points-missing" when there is no file; kDataLoss "points-corrupt" for a bad one.
StatusOr<std::vector<BonePoints>> ReadPointSets(const std::string& path);

}  // namespace handkin
