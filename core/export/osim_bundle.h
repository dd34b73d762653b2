// The .osim bundle (docs/design.md's export step): a zip holding
//
//   <name>/<name>.osim          the OpenSim 4 model (osim_model.h)
//   <name>/Geometry/<BONE>.vtp  each bone's surface from the reference segmentation, in the
//                               bone's Body frame, metres (OpenSim looks meshes up in Geometry/)
//   <name>/preview.svg          the hand and its joint axes in two views (hand_figure.h)
//
// Masses and inertias come from the same segmentation (mass_properties.h).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "core/export/bone_mesh.h"
#include "core/export/mass_properties.h"
#include "core/io/model_json.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct OsimBundleOptions {
  std::string name = "handkin_hand";  // folder and model file name in the zip: [A-Za-z0-9_-]+
  std::string credits;
  BoneMeshOptions mesh;
  double density_kg_per_mm3 = kBoneDensityKgPerMm3;
  // Called as bones are meshed: (done, total, message).
  std::function<void(int, int, std::string_view)> progress;

  bool IsValid(std::string* why) const;
};

struct OsimBundleSummary {
  int bodies = 0;  // bone bodies in the model
  int meshes = 0;
  int64_t triangles = 0;
  int64_t zip_bytes = 0;
};

// Writes the zip to `zip_path` (replacing it). The model comes decoded (KinematicsOf a Model,
// core/fitting/model.h). kInvalidArgument for bad options, kFailedPrecondition-worthy
// "model-degenerate" for a model that cannot be exported, kInternal when libzip cannot write.
StatusOr<OsimBundleSummary> WriteOsimBundle(const ModelKinematics& model,
                                            const LabelVolume& reference_labels,
                                            const std::string& zip_path,
                                            const OsimBundleOptions& options = {});

}  // namespace handkin
