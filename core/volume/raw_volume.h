// Internal to core/volume: a volume file's header and voxel buffer as its library gave them,
// before conversion to labels or grey values. Not for use outside core/volume/.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin::volume_internal {

struct RawVolume {
  VolumeHeader header;
  // header.layers * grid.VoxelCount() values of header.scalar_type; layer fastest, then i.
  const void* data = nullptr;
  // NIfTI scl_slope / scl_inter (slope 0 means "no scaling", as the standard says).
  double slope = 1.0;
  double intercept = 0.0;
  // Owns the library's buffer (nifti_image* or Nrrd*).
  std::shared_ptr<void> owner;

  int64_t ValueCount() const { return header.layers * header.grid.VoxelCount(); }
};

StatusOr<VolumeHeader> ReadNiftiHeader(const std::string& path, const VolumeLimits& limits);
StatusOr<RawVolume> LoadNifti(const std::string& path, const VolumeLimits& limits);
StatusOr<VolumeHeader> ReadNrrdHeader(const std::string& path, const VolumeLimits& limits);
StatusOr<RawVolume> LoadNrrd(const std::string& path, const VolumeLimits& limits);

// Checks shared by both formats; `what` names the file in messages.
Status CheckDimensions(const std::array<int64_t, 3>& dims, const VolumeLimits& limits);
Status CheckTransform(const Eigen::Matrix4d& index_to_scanner);

// Calls f(const T* values) with the buffer cast to its element type.
template <typename F>
decltype(auto) VisitTyped(ScalarType type, const void* data, F&& f) {
  switch (type) {
    case ScalarType::kUInt8: return f(static_cast<const uint8_t*>(data));
    case ScalarType::kInt8: return f(static_cast<const int8_t*>(data));
    case ScalarType::kUInt16: return f(static_cast<const uint16_t*>(data));
    case ScalarType::kInt16: return f(static_cast<const int16_t*>(data));
    case ScalarType::kUInt32: return f(static_cast<const uint32_t*>(data));
    case ScalarType::kInt32: return f(static_cast<const int32_t*>(data));
    case ScalarType::kUInt64: return f(static_cast<const uint64_t*>(data));
    case ScalarType::kInt64: return f(static_cast<const int64_t*>(data));
    case ScalarType::kFloat32: return f(static_cast<const float*>(data));
    case ScalarType::kFloat64: break;
  }
  return f(static_cast<const double*>(data));
}

}  // namespace handkin::volume_internal
