// Internal to core/volume: a volume file's header and voxel buffer as its library gave them,
// before conversion to labels or grey values. Not for use outside core/volume/.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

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
  // Owns the buffer (the file's bytes, a nifti_image* or a Nrrd*).
  std::shared_ptr<void> owner;

  int64_t ValueCount() const { return header.layers * header.grid.VoxelCount(); }
};

// ---- NIfTI (nifti_io.cc) --------------------------------------------------------------------

// A NIfTI header's meaning and where its voxels are.
struct NiftiHead {
  VolumeHeader header;
  int64_t data_offset = 0;  // vox_offset
  int64_t data_bytes = 0;   // voxels x bytes per voxel
  bool pair = false;        // a .hdr whose voxels are in a separate .img
  int swap_size = 0;        // > 1: the data's bytes are to be swapped in groups of this many
  double slope = 1.0, intercept = 0.0;
};

// `head`: the file's first bytes, decompressed (at least 348, or 540 for NIfTI-2). Refuses a
// pair's header unless limits.allow_detached_data. Opens no file.
StatusOr<NiftiHead> ParseNiftiHeader(const std::string& path, std::string_view head,
                                     const VolumeLimits& limits);
// Whether a file of `file_size` bytes (gzip or not) can hold what the header promises.
Status CheckNiftiDataFits(const std::string& path, const NiftiHead& head, int64_t file_size,
                          bool gzipped);
StatusOr<RawVolume> LoadNifti(const std::string& path, const VolumeLimits& limits);
StatusOr<RawVolume> LoadNiftiPair(const std::string& path, const NiftiHead& head,
                                  const VolumeLimits& limits);

// ---- NRRD (nrrd_io.cc) ----------------------------------------------------------------------

// An NRRD header's text, found by handkin before teem sees it.
struct NrrdHeaderText {
  std::string text;       // up to and including the empty line that ends it
  size_t length = 0;      // bytes, where attached data starts
  bool detached = false;  // a "data file" field (any case, spacing)
};
inline constexpr size_t kMaxNrrdHeaderLines = 4096;
inline constexpr size_t kMaxNrrdFieldLine = 400;     // bytes of a field line
inline constexpr size_t kMaxNrrdKeyValueLine = 900;  // bytes of a key:=value line
// `bytes` begin with "NRRD000"; `complete`: they are the whole file (a detached header may
// end at the end of the file). Refuses control characters (NUL, a lone CR: where teem's
// idea of a line would differ from this scan's), more than kMaxNrrdHeaderLines lines, field
// lines longer than kMaxNrrdFieldLine, and fields before the dimension or space they need.
StatusOr<NrrdHeaderText> ScanNrrdHeader(std::string_view bytes, bool complete);

struct NrrdHead {
  VolumeHeader header;
  int encoding = 0;  // nrrdEncodingType
  int64_t values = 0, value_bytes = 0;
};
// Refuses detached data, and bzip2/zrl unless allowed; teem parses the text from memory.
StatusOr<NrrdHead> ParseNrrdHeader(const std::string& path, const NrrdHeaderText& text,
                                   const VolumeLimits& limits);
// Whether `available` bytes after the header can hold the data in its encoding.
Status CheckNrrdDataFits(const std::string& path, const NrrdHead& head, int64_t available);
// Through teem from the file (detached data resolved by teem where that is allowed).
StatusOr<VolumeHeader> ReadNrrdHeader(const std::string& path, const VolumeLimits& limits);
// The data too. The caller has checked the header first (ReadNrrdHeader, or ScanNrrdHeader,
// ParseNrrdHeader and CheckNrrdDataFits): teem allocates what it says.
StatusOr<RawVolume> LoadNrrd(const std::string& path, const VolumeLimits& limits);

// ---- Checks shared by both formats ---------------------------------------------------------

// The gzip magic (RFC 1952) at the start of `bytes`.
inline bool IsGzip(std::string_view bytes) {
  return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
         static_cast<unsigned char>(bytes[1]) == 0x8b;
}

Status CheckDimensions(const std::array<int64_t, 3>& dims, const VolumeLimits& limits);
// `voxels` x `layers` values of `bytes_per_value`, plus the decoded copy, within max_bytes.
Status CheckMemory(int64_t voxels, int64_t layers, int64_t bytes_per_value,
                   const VolumeLimits& limits);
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
