// Volumes in and out: segmented label maps and grey-value MRI images as labs deliver them.
//
// Reading accepts NIfTI-1 and NIfTI-2 (.nii, .nii.gz; libnifti2) and NRRD (.nrrd, .nhdr,
// 3D Slicer's .seg.nrrd with segment names; teem). The format is told by the file's first
// bytes, not its name. Label maps may be of any integer type (or floating point holding only
// whole numbers); images of any numeric type. The voxel-to-scanner transform comes from the
// sform (else qform) of a NIfTI file, from the space directions and origin of an NRRD file;
// everything is converted to millimetres in a right-handed RAS frame.
//
// Every problem with a file is a Status with code kInvalidArgument and a stable reason:
//   volume-unreadable          the file cannot be opened or read
//   volume-wrong-magic         not a NIfTI-1/2 or NRRD file
//   volume-detached-data       an NRRD header naming a separate data file, where not allowed
//   volume-header-invalid      the header is malformed or inconsistent
//   volume-truncated           fewer data bytes than the header promises
//   volume-not-3d              fewer or more than 3 dimensions (beyond Slicer's layer axis)
//   volume-too-large           dimensions or bytes over VolumeLimits (checked before allocating)
//   volume-encoding-unsupported an NRRD encoding whose output cannot be bounded by its input
//                              (bzip2, zrl), where not allowed
//   volume-spacing-invalid     zero, negative or non-finite voxel spacing
//   volume-orientation-missing no usable orientation (NIfTI sform and qform codes both 0,
//                              NRRD without space directions), or a singular transform
//   volume-type-unsupported    a voxel type that cannot hold the data (complex, RGB, ...)
//   labels-not-integer         a label map with fractional values
//   labels-unknown             label values that stand for no bone of the mapping
//   labels-missing             bones of the mapping absent from the label map
//   labels-mapping-invalid     a bad BONE:VALUE mapping (see LabelMapping)
//   image-grid-mismatch        an image whose grid differs from its label map's
#pragma once

#include <array>
#include <climits>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/hand/label_mapping.h"
#include "core/hand/topology.h"
#include "core/util/status.h"
#include "core/volume/grid.h"

namespace handkin {

enum class VolumeFormat { kNifti1, kNifti2, kNrrd };
std::string_view VolumeFormatName(VolumeFormat format);

enum class ScalarType {
  kUInt8,
  kInt8,
  kUInt16,
  kInt16,
  kUInt32,
  kInt32,
  kUInt64,
  kInt64,
  kFloat32,
  kFloat64,
};
std::string_view ScalarTypeName(ScalarType type);
bool IsIntegerType(ScalarType type);

// Refuse files whose header asks for more than this, before any data is allocated.
struct VolumeLimits {
  int64_t max_dim = 4096;                 // voxels along any axis
  int64_t max_voxels = int64_t{1} << 31;  // voxels in all (about 2.1e9)
  // The memory one volume may take while it is read: its voxel data as stored plus the
  // decoded copy the pipeline keeps (4 bytes a voxel: float grey values, or a byte of bone
  // code with room to spare). Checked on the header, before anything is allocated.
  int64_t max_bytes = int64_t{4096} << 20;
  // NRRD detached headers name their data files ("data file: x.raw"), NIfTI pairs (.hdr/.img)
  // theirs by convention. Uploads turn this off: file names that come from clients never
  // become paths, and a header that names one is refused before any library parses it.
  bool allow_detached_data = true;
  // NRRD encodings whose decoded size is not bounded by the file's size (bzip2: up to ~10^7:1,
  // zrl: unbounded). Uploads turn this off; raw, ascii, hex and gzip (at most 1032:1) stay.
  bool allow_unbounded_encodings = true;

  // What the service applies to every uploaded file.
  static VolumeLimits ForUploads(int64_t max_bytes = int64_t{4096} << 20) {
    VolumeLimits l;
    l.max_bytes = max_bytes;
    l.allow_detached_data = false;
    l.allow_unbounded_encodings = false;
    return l;
  }
};

// A segment of a 3D Slicer .seg.nrrd ("Segment0_Name:=MC1", "_LabelValue", "_Layer").
struct SegmentInfo {
  std::string name;
  int64_t label_value = 0;
  int64_t layer = 0;
};

// What a file says about itself; read without the voxel data.
struct VolumeHeader {
  VolumeFormat format = VolumeFormat::kNifti1;
  ScalarType scalar_type = ScalarType::kUInt8;
  Grid grid;
  // "sform", "qform", "space directions (LPS)", ...
  std::string orientation_source;
  // Slicer segmentations: their segments, and the number of layers (a 4-D .seg.nrrd keeps
  // overlapping segments in separate layers along its first axis).
  std::vector<SegmentInfo> segments;
  int64_t layers = 1;
};

// The box of a bone's voxels in voxel indices, both corners inclusive; empty for a bone
// without voxels.
struct VoxelBox {
  std::array<int64_t, 3> lo{INT64_MAX, INT64_MAX, INT64_MAX}, hi{-1, -1, -1};
  bool empty() const { return hi[0] < 0; }
};

// A label map split into bones: one byte per voxel, 0 for background and Index(bone) + 1
// for a bone's voxels. Values that stand for no bone are 0 (where allowed).
struct LabelVolume {
  Grid grid;
  std::vector<uint8_t> bone_codes;
  std::array<int64_t, kBoneCount> voxel_counts{};
  LabelMapping mapping;  // the mapping that was applied
  // Label values that stand for no bone of the mapping and were read as background (only
  // when LabelReadOptions::allow_unknown_labels), with their voxel counts.
  std::vector<std::pair<int64_t, int64_t>> unknown_labels;

  static uint8_t CodeOf(Bone b) { return static_cast<uint8_t>(Index(b) + 1); }
  static std::optional<Bone> BoneOfCode(uint8_t code) {
    if (code == 0 || code > kBoneCount) return std::nullopt;
    return static_cast<Bone>(code - 1);
  }
  std::vector<Bone> BonesPresent() const;
  // Every bone's box, from one pass over the codes.
  std::array<VoxelBox, kBoneCount> BoneBoxes() const;
};

// Grey values as float, after the file's own scaling (NIfTI scl_slope / scl_inter).
struct GreyVolume {
  Grid grid;
  std::vector<float> values;
};

struct LabelReadOptions {
  // The label values of the bones. Unset: a .seg.nrrd's segment names (which must be bone
  // names), otherwise LabelMapping::Default().
  std::optional<LabelMapping> mapping;
  // Read values that stand for no bone as background instead of failing.
  bool allow_unknown_labels = false;
  // These values (sorted) are background whatever allow_unknown_labels says: the other
  // structures a label table names.
  std::vector<int64_t> background_values;
  // Fail unless every bone of the mapping has at least one voxel.
  bool require_all_bones = true;
  // False: every check and the voxel counts, but no bone_codes (validating an upload).
  bool keep_codes = true;
  VolumeLimits limits;

  // The upload's mapping and its choice for other values.
  void Use(const LabelSpec& spec) {
    mapping = spec.mapping;
    allow_unknown_labels = spec.other_background;
    background_values = spec.other_values;
  }
};

StatusOr<VolumeHeader> ReadVolumeHeader(const std::string& path, const VolumeLimits& limits = {});
// The same checks on a file's bytes in memory (all of them, or at least its header; a
// gzipped NIfTI file's header is decompressed from them). Opens no file, whatever the bytes
// say: a header naming a separate data file is refused ("volume-detached-data"). For the
// fuzzers and for callers that hold the bytes already.
StatusOr<VolumeHeader> ParseVolumeHeader(std::string_view bytes, const VolumeLimits& limits = {});
StatusOr<LabelVolume> ReadLabelVolume(const std::string& path,
                                      const LabelReadOptions& options = {});
StatusOr<GreyVolume> ReadGreyVolume(const std::string& path, const VolumeLimits& limits = {});
// Every check ReadGreyVolume makes, without converting the values: the grid.
StatusOr<Grid> CheckGreyVolume(const std::string& path, const VolumeLimits& limits = {});

// OK if the image lies on the label map's grid: same dimensions and every corner within
// 1 % of the smallest voxel spacing. Otherwise "image-grid-mismatch".
Status CheckSameGrid(const Grid& labels, const Grid& image);

// ---- Writing -------------------------------------------------------------------------------

struct NiftiWriteOptions {
  int version = 1;            // 1: NIfTI-1 (n+1), 2: NIfTI-2 (n+2)
  int compression_level = 6;  // gzip level for .nii.gz (1 fastest .. 9 smallest)
  std::string description;    // the header's descrip field (up to 79 characters)
};

// Writes a .nii or .nii.gz (by the path's ending) with sform and qform set to the grid's
// transform (code 1, scanner). data holds grid.VoxelCount() values, i fastest.
template <typename T>
Status WriteNifti(const std::string& path, const Grid& grid, std::span<const T> data,
                  const NiftiWriteOptions& options = {});

struct NrrdWriteOptions {
  bool gzip = true;
  // Written as "space: left-posterior-superior" (3D Slicer's default) or RAS.
  bool lps = true;
  // Extra key/value pairs ("Segment0_Name" -> "MC1").
  std::vector<std::pair<std::string, std::string>> key_values;
  // Dimensions of a leading layer axis (4-D .seg.nrrd); 1 for an ordinary 3-D volume. data
  // then holds layers * VoxelCount() values, layer fastest.
  int64_t layers = 1;
};

template <typename T>
Status WriteNrrd(const std::string& path, const Grid& grid, std::span<const T> data,
                 const NrrdWriteOptions& options = {});

// Writes a label map with the values of `mapping` (uint8 if they all fit, else uint16).
Status WriteLabelVolumeNifti(const std::string& path, const LabelVolume& volume,
                             const LabelMapping& mapping, const NiftiWriteOptions& options = {});

}  // namespace handkin
