// Reading volumes: the format from the first bytes, then labels or grey values.
#include <fmt/format.h>
#include <zlib.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string_view>
#include <unordered_map>

#include "core/hand/bone_names.h"
#include "core/hand/label_mapping.h"
#include "core/volume/raw_volume.h"
#include "core/volume/volume.h"

namespace handkin {

using volume_internal::RawVolume;
using volume_internal::VisitTyped;

std::string_view VolumeFormatName(VolumeFormat format) {
  switch (format) {
    case VolumeFormat::kNifti1: return "NIfTI-1";
    case VolumeFormat::kNifti2: return "NIfTI-2";
    case VolumeFormat::kNrrd: return "NRRD";
  }
  return "unknown";
}

std::string_view ScalarTypeName(ScalarType type) {
  switch (type) {
    case ScalarType::kUInt8: return "uint8";
    case ScalarType::kInt8: return "int8";
    case ScalarType::kUInt16: return "uint16";
    case ScalarType::kInt16: return "int16";
    case ScalarType::kUInt32: return "uint32";
    case ScalarType::kInt32: return "int32";
    case ScalarType::kUInt64: return "uint64";
    case ScalarType::kInt64: return "int64";
    case ScalarType::kFloat32: return "float32";
    case ScalarType::kFloat64: return "float64";
  }
  return "unknown";
}

bool IsIntegerType(ScalarType type) {
  return type != ScalarType::kFloat32 && type != ScalarType::kFloat64;
}

std::vector<Bone> LabelVolume::BonesPresent() const {
  std::vector<Bone> out;
  for (int i = 0; i < kBoneCount; ++i) {
    if (voxel_counts[i] > 0) out.push_back(static_cast<Bone>(i));
  }
  return out;
}

std::array<VoxelBox, kBoneCount> LabelVolume::BoneBoxes() const {
  std::array<VoxelBox, kBoneCount> boxes;
  int64_t n = 0;
  for (int64_t k = 0; k < grid.dims[2]; ++k)
    for (int64_t j = 0; j < grid.dims[1]; ++j)
      for (int64_t i = 0; i < grid.dims[0]; ++i, ++n) {
        const std::optional<Bone> bone = BoneOfCode(bone_codes[n]);
        if (!bone) continue;
        VoxelBox& b = boxes[Index(*bone)];
        const std::array<int64_t, 3> at = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          b.lo[a] = std::min(b.lo[a], at[a]);
          b.hi[a] = std::max(b.hi[a], at[a]);
        }
      }
  return boxes;
}

namespace volume_internal {

Status CheckDimensions(const std::array<int64_t, 3>& dims, const VolumeLimits& limits) {
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 1) {
      return InvalidArgumentError("volume-header-invalid",
                                  fmt::format("dimension {} has size {}", a + 1, dims[a]));
    }
    if (dims[a] > limits.max_dim) {
      return InvalidArgumentError(
          "volume-too-large",
          fmt::format("{} x {} x {} voxels: dimension {} exceeds the limit of {}", dims[0], dims[1],
                      dims[2], a + 1, limits.max_dim));
    }
  }
  // Each factor is at most max_dim (<< 2^21), so the product cannot overflow int64.
  const int64_t voxels = dims[0] * dims[1] * dims[2];
  if (voxels > limits.max_voxels) {
    return InvalidArgumentError(
        "volume-too-large", fmt::format("{} x {} x {} = {} voxels exceeds the limit of {}", dims[0],
                                        dims[1], dims[2], voxels, limits.max_voxels));
  }
  return Status::Ok();
}

Status CheckMemory(int64_t voxels, int64_t layers, int64_t bytes_per_value,
                   const VolumeLimits& limits) {
  // Each factor is bounded by CheckDimensions (voxels < 2^36, layers <= 64, bytes <= 8).
  const int64_t needed = voxels * layers * bytes_per_value + voxels * 4;
  if (needed > limits.max_bytes) {
    return InvalidArgumentError(
        "volume-too-large",
        fmt::format("{} voxels of {} byte(s){} need {} MiB to read; the limit is {} MiB", voxels,
                    bytes_per_value, layers > 1 ? fmt::format(" in {} layers", layers) : "",
                    (needed + (1 << 20) - 1) >> 20, limits.max_bytes >> 20));
  }
  return Status::Ok();
}

Status CheckTransform(const Eigen::Matrix4d& m) {
  if (!m.allFinite()) {
    return InvalidArgumentError("volume-orientation-missing",
                                "the voxel-to-scanner transform has non-finite entries");
  }
  const Eigen::Matrix3d d = m.topLeftCorner<3, 3>();
  const Eigen::Vector3d lengths = d.colwise().norm();
  // Spacings beyond these are no scan's: a header that says so is broken, and the
  // pipeline's tolerances (fractions of a voxel) would be meaningless.
  constexpr double kMinSpacingMm = 1e-3, kMaxSpacingMm = 1e4;
  for (int a = 0; a < 3; ++a) {
    if (!(lengths[a] >= kMinSpacingMm && lengths[a] <= kMaxSpacingMm)) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("the voxel spacing along axis {} is {} mm; it must lie between {} and {} mm",
                      a + 1, lengths[a], kMinSpacingMm, kMaxSpacingMm));
    }
  }
  if (std::abs(d.determinant()) < 1e-6 * lengths.prod()) {
    return InvalidArgumentError("volume-orientation-missing",
                                "the voxel-to-scanner transform is singular (axes are parallel)");
  }
  return Status::Ok();
}

}  // namespace volume_internal

namespace {

// A file's first bytes (decompressed when it is gzipped): enough for any header handkin
// accepts (NRRD headers up to 1 MiB).
constexpr size_t kHeadBytes = 1 << 20;

struct Head {
  std::string bytes;
  bool gzipped = false;
  bool complete = false;  // `bytes` hold the whole (decompressed) file
  int64_t file_size = 0;  // as stored
};

StatusOr<Head> HeadOfFile(const std::string& path) {
  std::error_code ec;
  Head head;
  head.file_size = static_cast<int64_t>(std::filesystem::file_size(path, ec));
  if (ec) {
    return InvalidArgumentError("volume-unreadable",
                                fmt::format("cannot read {}: {}", path, ec.message()));
  }
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) {
    return InvalidArgumentError("volume-unreadable",
                                fmt::format("cannot open {}: {}", path, std::strerror(errno)));
  }
  head.bytes.resize(kHeadBytes);
  const int got = gzread(f, head.bytes.data(), static_cast<unsigned>(head.bytes.size()));
  head.gzipped = gzdirect(f) == 0;
  gzclose(f);
  head.bytes.resize(got > 0 ? static_cast<size_t>(got) : 0);
  head.complete = head.bytes.size() < kHeadBytes;
  return head;
}

Head HeadOfBytes(std::string_view bytes) {
  Head head;
  head.file_size = static_cast<int64_t>(bytes.size());
  head.gzipped = volume_internal::IsGzip(bytes);
  if (!head.gzipped) {
    head.bytes = std::string(bytes.substr(0, kHeadBytes));
    head.complete = bytes.size() <= kHeadBytes;
    return head;
  }
  z_stream z{};
  if (inflateInit2(&z, 15 + 16) != Z_OK) return head;
  head.bytes.resize(kHeadBytes);
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(std::min<size_t>(bytes.size(), UINT32_MAX));
  z.next_out = reinterpret_cast<Bytef*>(head.bytes.data());
  z.avail_out = static_cast<uInt>(head.bytes.size());
  const int rc = inflate(&z, Z_FINISH);
  head.bytes.resize(head.bytes.size() - z.avail_out);
  head.complete = rc == Z_STREAM_END;
  inflateEnd(&z);
  return head;
}

bool IsNiftiSize(std::string_view head) {
  if (head.size() < 4) return false;
  int32_t size;
  std::memcpy(&size, head.data(), 4);
  const int32_t swapped = static_cast<int32_t>(__builtin_bswap32(static_cast<uint32_t>(size)));
  return size == 348 || size == 540 || swapped == 348 || swapped == 540;
}

Status WrongMagic(const std::string& path, std::string_view head) {
  std::string hex;
  for (size_t i = 0; i < std::min<size_t>(8, head.size()); ++i) {
    hex += fmt::format("{:02x} ", static_cast<unsigned char>(head[i]));
  }
  if (!hex.empty()) hex.pop_back();
  if (head.empty())
    return InvalidArgumentError("volume-truncated", fmt::format("{} is empty", path));
  return InvalidArgumentError(
      "volume-wrong-magic",
      fmt::format("{} is neither NIfTI-1/2 (.nii, .nii.gz) nor NRRD (.nrrd, .seg.nrrd): its "
                  "first bytes are {}",
                  path, hex));
}

// What a file's header says, every check made that the header allows: format, dimensions,
// memory, orientation, whether the file can hold the data it promises. `from_file`: the head
// was read from `path`, so that teem may resolve a detached header's data file where that is
// allowed.
StatusOr<VolumeHeader> HeaderOfHead(const std::string& path, const Head& head,
                                    const VolumeLimits& limits, bool from_file) {
  if (head.bytes.rfind("NRRD000", 0) == 0) {
    if (head.gzipped) {
      return InvalidArgumentError(
          "volume-wrong-magic",
          fmt::format("{} is a gzipped NRRD file; compress its data with 'encoding: gzip' "
                      "instead of the whole file",
                      path));
    }
    HANDKIN_ASSIGN_OR_RETURN(const volume_internal::NrrdHeaderText text,
                             volume_internal::ScanNrrdHeader(head.bytes, head.complete));
    if (text.detached && limits.allow_detached_data && from_file) {
      return volume_internal::ReadNrrdHeader(path, limits);
    }
    HANDKIN_ASSIGN_OR_RETURN(const volume_internal::NrrdHead h,
                             volume_internal::ParseNrrdHeader(path, text, limits));
    HANDKIN_RETURN_IF_ERROR(volume_internal::CheckNrrdDataFits(
        path, h, head.file_size - static_cast<int64_t>(text.length)));
    return h.header;
  }
  if (IsNiftiSize(head.bytes)) {
    HANDKIN_ASSIGN_OR_RETURN(const volume_internal::NiftiHead h,
                             volume_internal::ParseNiftiHeader(path, head.bytes, limits));
    if (!h.pair) {
      HANDKIN_RETURN_IF_ERROR(
          volume_internal::CheckNiftiDataFits(path, h, head.file_size, head.gzipped));
    }
    return h.header;
  }
  return WrongMagic(path, head.bytes);
}

StatusOr<RawVolume> LoadRaw(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(const Head head, HeadOfFile(path));
  // Every header check before any voxel is read or allocated.
  HANDKIN_RETURN_IF_ERROR(HeaderOfHead(path, head, limits, /*from_file=*/true).status());
  if (head.bytes.rfind("NRRD000", 0) == 0) return volume_internal::LoadNrrd(path, limits);
  return volume_internal::LoadNifti(path, limits);
}

constexpr uint8_t kUnknownCode = 0xFF;

// Bone codes for label values, one table per layer. Values beyond the table are unknown.
struct LabelLookup {
  std::vector<std::vector<uint8_t>> per_layer;

  uint8_t CodeOf(int64_t layer, int64_t value) const {
    const auto& t = per_layer[static_cast<size_t>(layer)];
    if (value < 0 || value >= static_cast<int64_t>(t.size())) return kUnknownCode;
    return t[static_cast<size_t>(value)];
  }
};

// Where the bones' label values come from: the caller's mapping, a .seg.nrrd's segment names,
// or the default.
StatusOr<LabelLookup> BuildLookup(const std::string& path, const VolumeHeader& header,
                                  const LabelReadOptions& options, LabelMapping& mapping) {
  LabelLookup lookup;
  lookup.per_layer.resize(static_cast<size_t>(header.layers));
  auto put = [&](int64_t layer, int64_t value, uint8_t code) {
    auto& t = lookup.per_layer[static_cast<size_t>(layer)];
    if (static_cast<int64_t>(t.size()) <= value)
      t.resize(static_cast<size_t>(value) + 1, kUnknownCode);
    t[static_cast<size_t>(value)] = code;
  };
  for (int64_t l = 0; l < header.layers; ++l) put(l, 0, 0);

  const bool from_segments = !options.mapping && !header.segments.empty();
  if (!from_segments) {
    mapping = options.mapping.value_or(LabelMapping::Default());
    for (const auto& b : AllBones()) {
      if (auto v = mapping.LabelOf(b.bone)) {
        if (*v > kMaxLabelValue) {
          return InvalidArgumentError(
              "labels-mapping-invalid",
              fmt::format("label value {} for {} is above {}", *v, b.name, kMaxLabelValue));
        }
        for (int64_t l = 0; l < header.layers; ++l) put(l, *v, LabelVolume::CodeOf(b.bone));
      }
    }
    return lookup;
  }

  mapping = LabelMapping();
  std::vector<std::string> strangers;
  for (const SegmentInfo& s : header.segments) {
    // Segment names as labs write them ("Proximal phalanx 2", "R_PP2"): the same matcher as
    // label tables (core/hand/bone_names.h); a name that is no bone, or not clearly one, is
    // another structure.
    std::optional<Bone> bone = BoneFromName(s.name);
    if (!bone) {
      const BoneNameMatch m = MatchBoneName(s.name);
      if (m.kind == BoneNameMatch::Kind::kBone) bone = m.bone;
    }
    if (!bone) {
      if (!options.allow_unknown_labels) strangers.push_back(s.name);
      continue;
    }
    if (s.label_value == 0 || s.label_value > kMaxLabelValue) {
      return InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("{}: segment {} has label value {}", path, s.name, s.label_value));
    }
    if (mapping.Contains(*bone)) {
      return InvalidArgumentError(
          "labels-mapping-invalid",
          fmt::format("{}: two segments are named {}", path, NameOf(*bone)));
    }
    // Two segments may share a value in different layers, so the mapping records the bones
    // only through the lookup; LabelMapping keeps the first value for reporting.
    (void)mapping.Set(*bone, s.label_value);
    put(s.layer, s.label_value, LabelVolume::CodeOf(*bone));
  }
  if (!strangers.empty()) {
    std::string names;
    for (const auto& n : strangers) names += (names.empty() ? "'" : ", '") + n + "'";
    return InvalidArgumentError(
        "labels-unknown",
        fmt::format("{}: segment(s) {} are not bone names (MC1-MC5, PP1-PP5, PM2-PM5, PD1-PD5); "
                    "rename them or give a label mapping",
                    path, names));
  }
  return lookup;
}

std::string DescribeUnknown(const std::vector<std::pair<int64_t, int64_t>>& unknown,
                            int64_t distinct) {
  std::string out;
  for (size_t i = 0; i < std::min<size_t>(unknown.size(), 6); ++i) {
    if (!out.empty()) out += ", ";
    out += fmt::format("{} ({} voxels)", unknown[i].first, unknown[i].second);
  }
  if (distinct > 6) out += fmt::format(" and {} more", distinct - 6);
  return out;
}

}  // namespace

StatusOr<VolumeHeader> ReadVolumeHeader(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(const Head head, HeadOfFile(path));
  return HeaderOfHead(path, head, limits, /*from_file=*/true);
}

StatusOr<VolumeHeader> ParseVolumeHeader(std::string_view bytes, const VolumeLimits& limits) {
  return HeaderOfHead("the volume", HeadOfBytes(bytes), limits, /*from_file=*/false);
}

StatusOr<LabelVolume> ReadLabelVolume(const std::string& path, const LabelReadOptions& options) {
  HANDKIN_ASSIGN_OR_RETURN(RawVolume raw, LoadRaw(path, options.limits));
  LabelVolume out;
  out.grid = raw.header.grid;
  HANDKIN_ASSIGN_OR_RETURN(const LabelLookup lookup,
                           BuildLookup(path, raw.header, options, out.mapping));

  const bool scaled = raw.slope != 0.0 && (raw.slope != 1.0 || raw.intercept != 0.0);
  const int64_t voxels = raw.header.grid.VoxelCount();
  const int64_t layers = raw.header.layers;
  if (options.keep_codes) out.bone_codes.assign(static_cast<size_t>(voxels), 0);
  std::unordered_map<int64_t, int64_t> unknown;
  int64_t fractional_at = -1;
  double fractional_value = 0;

  VisitTyped(raw.header.scalar_type, raw.data, [&](const auto* values) {
    using T = std::remove_cv_t<std::remove_pointer_t<decltype(values)>>;
    for (int64_t p = 0; p < voxels; ++p) {
      uint8_t first = 0;
      for (int64_t l = 0; l < layers; ++l) {
        const T raw_value = values[p * layers + l];
        int64_t value;
        if constexpr (std::is_floating_point_v<T>) {
          const double v = scaled ? raw.slope * raw_value + raw.intercept : raw_value;
          if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 9.0e15) {
            fractional_at = p;
            fractional_value = v;
            return;
          }
          value = static_cast<int64_t>(v);
        } else {
          if (scaled) {
            const double v = raw.slope * static_cast<double>(raw_value) + raw.intercept;
            if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 9.0e15) {
              fractional_at = p;
              fractional_value = v;
              return;
            }
            value = static_cast<int64_t>(v);
          } else if constexpr (std::is_same_v<T, uint64_t>) {
            value =
                raw_value > static_cast<uint64_t>(INT64_MAX) ? -1 : static_cast<int64_t>(raw_value);
          } else {
            value = static_cast<int64_t>(raw_value);
          }
        }
        if (value == 0) continue;
        const uint8_t code = lookup.CodeOf(l, value);
        if (code == kUnknownCode) {
          if (unknown.size() < 100000 || unknown.count(value)) ++unknown[value];
          continue;
        }
        // Overlapping layers: the first layer's segment wins.
        if (first == 0) first = code;
      }
      if (first != 0) {
        ++out.voxel_counts[first - 1];
        if (options.keep_codes) out.bone_codes[static_cast<size_t>(p)] = first;
      }
    }
  });

  if (fractional_at >= 0) {
    const int64_t nx = out.grid.dims[0], ny = out.grid.dims[1];
    return InvalidArgumentError(
        "labels-not-integer",
        fmt::format("{}: a label map must hold whole numbers, but voxel ({}, {}, {}) holds {}; "
                    "is this a grey-value image?",
                    path, fractional_at % nx, (fractional_at / nx) % ny, fractional_at / (nx * ny),
                    fractional_value));
  }

  std::vector<std::pair<int64_t, int64_t>> unknown_sorted(unknown.begin(), unknown.end());
  std::sort(unknown_sorted.begin(), unknown_sorted.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  // Values named as other structures (a label table's) are background; any other unknown
  // value still needs allow_unknown_labels.
  std::vector<std::pair<int64_t, int64_t>> strangers;
  for (const auto& u : unknown_sorted) {
    if (!std::binary_search(options.background_values.begin(), options.background_values.end(),
                            u.first))
      strangers.push_back(u);
  }
  if (!strangers.empty() && !options.allow_unknown_labels) {
    return InvalidArgumentError(
        "labels-unknown",
        fmt::format("{}: label value(s) {} stand for no bone of the mapping {}; give a label "
                    "mapping that names them",
                    path, DescribeUnknown(strangers, static_cast<int64_t>(strangers.size())),
                    out.mapping.ToString()));
  }
  out.unknown_labels = std::move(unknown_sorted);

  if (options.require_all_bones) {
    std::string missing;
    for (const auto& b : AllBones()) {
      const auto v = out.mapping.LabelOf(b.bone);
      if (v && out.voxel_counts[Index(b.bone)] == 0) {
        if (!missing.empty()) missing += ", ";
        missing += fmt::format("{} (label {})", b.name, *v);
      }
    }
    if (!missing.empty()) {
      return InvalidArgumentError(
          "labels-missing",
          fmt::format("{}: no voxels for {}; every bone of the label mapping must be segmented",
                      path, missing));
    }
  }
  return out;
}

namespace {

// The grey values after scaling, into `out` when given; the first non-finite one refused.
Status ScanGrey(const std::string& path, const RawVolume& raw, float* out) {
  if (raw.header.layers != 1) {
    return InvalidArgumentError(
        "volume-not-3d",
        fmt::format("{} has {} layers; a grey-value image must be 3-D", path, raw.header.layers));
  }
  const int64_t n = raw.header.grid.VoxelCount();
  const bool scaled = raw.slope != 0.0 && (raw.slope != 1.0 || raw.intercept != 0.0);
  int64_t bad_at = -1;
  VisitTyped(raw.header.scalar_type, raw.data, [&](const auto* values) {
    for (int64_t p = 0; p < n; ++p) {
      const double v = scaled ? raw.slope * static_cast<double>(values[p]) + raw.intercept
                              : static_cast<double>(values[p]);
      // Finite as the float it is kept as: a scaling can carry a finite value beyond it.
      if (!std::isfinite(v) || std::abs(v) > std::numeric_limits<float>::max()) {
        bad_at = p;
        return;
      }
      if (out) out[p] = static_cast<float>(v);
    }
  });
  if (bad_at >= 0) {
    return InvalidArgumentError(
        "image-values-invalid",
        fmt::format("{}: voxel {} holds a value that is not a finite float (NaN, infinity, or "
                    "beyond 3.4e38 after scaling)",
                    path, bad_at));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<GreyVolume> ReadGreyVolume(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(RawVolume raw, LoadRaw(path, limits));
  GreyVolume out;
  out.grid = raw.header.grid;
  if (raw.header.layers == 1) out.values.resize(static_cast<size_t>(out.grid.VoxelCount()));
  HANDKIN_RETURN_IF_ERROR(ScanGrey(path, raw, out.values.data()));
  return out;
}

StatusOr<Grid> CheckGreyVolume(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(RawVolume raw, LoadRaw(path, limits));
  HANDKIN_RETURN_IF_ERROR(ScanGrey(path, raw, nullptr));
  return raw.header.grid;
}

Status CheckSameGrid(const Grid& labels, const Grid& image) {
  if (labels.dims != image.dims) {
    return InvalidArgumentError(
        "image-grid-mismatch",
        fmt::format("the image has {} x {} x {} voxels but its label map {} x {} x {}; both must "
                    "lie on the same grid",
                    image.dims[0], image.dims[1], image.dims[2], labels.dims[0], labels.dims[1],
                    labels.dims[2]));
  }
  const double tolerance = 0.01 * labels.Spacing().minCoeff();
  const double d = labels.CornerDistance(image);
  if (!(d <= tolerance)) {
    return InvalidArgumentError(
        "image-grid-mismatch",
        fmt::format("the image's voxels lie up to {:.3g} mm away from its label map's (allowed "
                    "{:.3g} mm); both must lie on the same grid",
                    d, tolerance));
  }
  return Status::Ok();
}

}  // namespace handkin
