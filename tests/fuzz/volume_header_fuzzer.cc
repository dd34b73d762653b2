// NIfTI-1/2 (plain and gzipped) and NRRD headers (attached, detached, Slicer .seg.nrrd) read
// from memory by ParseVolumeHeader, under the limits the service applies to uploads (64 MiB
// here, so that what passes stays cheap) and under the default limits of local files. The
// bytes may say anything: the parse refuses or accepts, within the limits, never opens a file
// for them, never crashes or allocates more than the header can justify.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/volume/volume.h"
#include "tests/fuzz/fuzz_checks.h"

namespace {

using handkin::fuzz::Check;

int64_t BytesPerValue(handkin::ScalarType type) {
  switch (type) {
    case handkin::ScalarType::kUInt8:
    case handkin::ScalarType::kInt8: return 1;
    case handkin::ScalarType::kUInt16:
    case handkin::ScalarType::kInt16: return 2;
    case handkin::ScalarType::kUInt32:
    case handkin::ScalarType::kInt32:
    case handkin::ScalarType::kFloat32: return 4;
    case handkin::ScalarType::kUInt64:
    case handkin::ScalarType::kInt64:
    case handkin::ScalarType::kFloat64: return 8;
  }
  handkin::fuzz::Fail("a scalar type outside the enum");
}

void CheckParse(std::string_view bytes, const handkin::VolumeLimits& limits,
                std::string_view which) {
  const handkin::StatusOr<handkin::VolumeHeader> header =
      handkin::ParseVolumeHeader(bytes, limits);
  if (!header.ok()) {
    handkin::fuzz::CheckRefusal(header.status(), which);
    return;
  }
  const handkin::Grid& grid = header->grid;
  for (const int64_t d : grid.dims) {
    Check(d >= 1 && d <= limits.max_dim, "every dimension within 1..max_dim", which);
  }
  Check(grid.VoxelCount() <= limits.max_voxels, "the voxel count within max_voxels", which);
  Check(header->layers >= 1, "at least one layer", which);
  // The stored voxel data alone (the budget also covers the decoded copy) fits max_bytes.
  int64_t stored = 0;
  const bool overflow =
      __builtin_mul_overflow(grid.VoxelCount(), header->layers, &stored) ||
      __builtin_mul_overflow(stored, BytesPerValue(header->scalar_type), &stored);
  Check(!overflow && stored <= limits.max_bytes, "the voxel data within max_bytes", which);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      Check(std::isfinite(grid.index_to_scanner(r, c)), "a finite voxel-to-scanner transform",
            which);
    }
  }
  const Eigen::Vector3d spacing = grid.Spacing();
  for (int a = 0; a < 3; ++a) {
    Check(std::isfinite(spacing[a]) && spacing[a] > 0, "a positive finite spacing", which);
  }
  Check(std::isfinite(grid.Directions().determinant()) && grid.Directions().determinant() != 0,
        "a regular transform", which);
  Check(handkin::IsValidUtf8(header->orientation_source), "orientation_source is text", which);
  for (const handkin::SegmentInfo& s : header->segments) {
    // Segment names go into JSON (inspect, validation problems): they must be text.
    Check(handkin::IsValidUtf8(s.name), "a segment name is valid UTF-8", which);
    Check(s.layer >= 0 && s.layer < header->layers, "a segment's layer exists", which);
    Check(s.label_value >= 0, "a segment's label value is non-negative", which);
  }
  handkin::fuzz::Say(which, std::string(handkin::VolumeFormatName(header->format)) + " " +
                                std::string(handkin::ScalarTypeName(header->scalar_type)) + ", " +
                                grid.Describe() + ", " + header->orientation_source + ", " +
                                std::to_string(header->segments.size()) + " segment(s), " +
                                std::to_string(header->layers) + " layer(s)");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = handkin::fuzz::AsText(data, size);
  static const handkin::VolumeLimits uploads = handkin::VolumeLimits::ForUploads(int64_t{64} << 20);
  static const handkin::VolumeLimits defaults;
  CheckParse(bytes, uploads, "upload limits");
  CheckParse(bytes, defaults, "default limits");
  return 0;
}
