// What ingest and registration share: a hand's postures with their stored files, and a
// posture's bone points (read from the point store, or extracted and stored).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/registration/bone_points.h"
#include "core/util/parallel.h"
#include "core/util/status.h"
#include "core/volume/volume.h"
#include "server/service/sqlite_backend.h"

namespace handkin {

// A posture with its stored files: a label map (and perhaps an image), or an image alone
// (registered into the image, issue 18). Its name, the files' paths and where its points go.
struct PostureFiles {
  std::string name;
  std::string labels, image;  // paths; either may be empty, not both
  std::optional<std::string> mapping;
  std::string points;                       // where its point sets are (or go)
  std::string labels_sha256, image_sha256;  // what was stored when they were resolved

  // Whether the posture still has these files (inside the caller's transaction): an upload
  // since they were resolved makes what was computed from them stale.
  StatusOr<bool> StillStored(Database& db, const std::string& hand) const;
};

// The hand's postures that have a label map, by name.
StatusOr<std::vector<PostureFiles>> PosturesOf(SqliteBackend& backend, Database& db,
                                               const std::string& hand);
// The hand's postures that have an image and no label map, by name (no points: the image
// registration finds its own).
StatusOr<std::vector<PostureFiles>> ImagePosturesOf(SqliteBackend& backend, Database& db,
                                                    const std::string& hand);

// How the posture's label map is read: with its label specification, bones allowed to be
// missing, within the upload limits.
StatusOr<LabelReadOptions> LabelReadOptionsOf(const PostureFiles& p, const VolumeLimits& limits);

// The posture's bone points: stored by its ingest, or extracted now (and stored).
StatusOr<std::vector<BonePoints>> PointsOf(const PostureFiles& p, const VolumeLimits& limits,
                                           ParallelFor& pool);

}  // namespace handkin
