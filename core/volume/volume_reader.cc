// Reading volumes: the format from the first bytes, then labels or grey values.
#include <fmt/format.h>
#include <unistd.h>
#include <zlib.h>

#include <Eigen/LU>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string_view>
#include <unordered_map>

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

Status CheckTransform(const Eigen::Matrix4d& m) {
  if (!m.allFinite()) {
    return InvalidArgumentError("volume-orientation-missing",
                                "the voxel-to-scanner transform has non-finite entries");
  }
  const Eigen::Matrix3d d = m.topLeftCorner<3, 3>();
  const Eigen::Vector3d lengths = d.colwise().norm();
  for (int a = 0; a < 3; ++a) {
    if (!(lengths[a] > 0)) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("the voxel spacing along axis {} is {}; it must be non-zero", a + 1,
                      lengths[a]));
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

struct Sniffed {
  VolumeFormat family;  // kNifti1 stands for either NIfTI version here
  bool detached_data = false;
  bool gzipped = false;
};

StatusOr<Sniffed> SniffFormat(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) {
    return InvalidArgumentError("volume-unreadable",
                                fmt::format("cannot open {}: {}", path, std::strerror(errno)));
  }
  std::string head(8192, '\0');
  const int got = gzread(f, head.data(), static_cast<unsigned>(head.size()));
  const bool gzipped = gzdirect(f) == 0;
  gzclose(f);
  if (got <= 0) {
    return InvalidArgumentError("volume-truncated", fmt::format("{} is empty", path));
  }
  head.resize(static_cast<size_t>(got));

  if (head.rfind("NRRD000", 0) == 0) {
    if (gzipped) {
      return InvalidArgumentError(
          "volume-wrong-magic",
          fmt::format("{} is a gzipped NRRD file; compress its data with 'encoding: gzip' "
                      "instead of the whole file",
                      path));
    }
    Sniffed s{VolumeFormat::kNrrd};
    // Header lines end at the first empty line.
    size_t pos = 0;
    while (pos < head.size()) {
      size_t eol = head.find('\n', pos);
      if (eol == std::string::npos) eol = head.size();
      std::string_view line(head.data() + pos, eol - pos);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty()) break;
      if (line.rfind("data file:", 0) == 0 || line.rfind("datafile:", 0) == 0) {
        s.detached_data = true;
      }
      pos = eol + 1;
    }
    return s;
  }
  if (head.size() >= 4) {
    int32_t size;
    std::memcpy(&size, head.data(), 4);
    const int32_t swapped = static_cast<int32_t>(__builtin_bswap32(static_cast<uint32_t>(size)));
    if (size == 348 || size == 540 || swapped == 348 || swapped == 540) {
      return Sniffed{VolumeFormat::kNifti1, false, gzipped};
    }
  }
  std::string hex;
  for (size_t i = 0; i < std::min<size_t>(8, head.size()); ++i) {
    hex += fmt::format("{:02x} ", static_cast<unsigned char>(head[i]));
  }
  if (!hex.empty()) hex.pop_back();
  return InvalidArgumentError(
      "volume-wrong-magic",
      fmt::format("{} is neither NIfTI-1/2 (.nii, .nii.gz) nor NRRD (.nrrd, .seg.nrrd): its "
                  "first bytes are {}",
                  path, hex));
}

// libnifti2 opens only files named .nii, .nii.gz (or .hdr): a file told NIfTI by its bytes but
// named otherwise (an upload, a content-addressed store) is read through a symbolic link with
// the right suffix, removed afterwards.
struct NiftiName {
  std::string path;
  Status status;
  bool linked = false;

  NiftiName(const std::string& original, bool gzipped) : path(original) {
    const auto ends = [&](std::string_view suffix) {
      return original.size() >= suffix.size() &&
             original.compare(original.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (ends(".nii") || ends(".nii.gz") || ends(".hdr") || ends(".hdr.gz")) return;
    std::error_code ec;
    const std::filesystem::path target = std::filesystem::absolute(original, ec);
    static std::atomic<uint64_t> counter{0};
    path = (std::filesystem::temp_directory_path(ec) /
            fmt::format("handkin-{}-{}{}", ::getpid(), counter++, gzipped ? ".nii.gz" : ".nii"))
               .string();
    std::filesystem::create_symlink(target, path, ec);
    if (ec) {
      status = UnavailableError("volume-unreadable", fmt::format("cannot link {} as {}: {}",
                                                                 original, path, ec.message()));
      path = original;
      return;
    }
    linked = true;
  }
  ~NiftiName() {
    std::error_code ec;
    if (linked) std::filesystem::remove(path, ec);
  }
};

StatusOr<RawVolume> LoadRaw(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(const Sniffed s, SniffFormat(path));
  if (s.family == VolumeFormat::kNrrd) {
    if (s.detached_data && !limits.allow_detached_data) {
      return InvalidArgumentError(
          "volume-detached-data",
          fmt::format("{} is an NRRD header that names a separate data file; send a single "
                      ".nrrd file with its data attached",
                      path));
    }
    return volume_internal::LoadNrrd(path, limits);
  }
  const NiftiName named(path, s.gzipped);
  HANDKIN_RETURN_IF_ERROR(named.status);
  auto raw = volume_internal::LoadNifti(named.path, limits);
  if (!raw.ok() && named.path != path) {
    return Status(raw.status().code(), raw.status().reason(), raw.status().message())
        .WithContext(path);
  }
  return raw;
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
        if (*v > 65535) {
          return InvalidArgumentError(
              "labels-mapping-invalid",
              fmt::format("label value {} for {} is above 65535", *v, b.name));
        }
        for (int64_t l = 0; l < header.layers; ++l) put(l, *v, LabelVolume::CodeOf(b.bone));
      }
    }
    return lookup;
  }

  mapping = LabelMapping();
  std::vector<std::string> strangers;
  for (const SegmentInfo& s : header.segments) {
    const auto bone = BoneFromName(s.name);
    if (!bone) {
      if (!options.allow_unknown_labels) strangers.push_back(s.name);
      continue;
    }
    if (s.label_value == 0 || s.label_value > 65535) {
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
  HANDKIN_ASSIGN_OR_RETURN(const Sniffed s, SniffFormat(path));
  if (s.family == VolumeFormat::kNrrd) {
    if (s.detached_data && !limits.allow_detached_data) {
      return InvalidArgumentError("volume-detached-data",
                                  fmt::format("{} names a separate data file", path));
    }
    return volume_internal::ReadNrrdHeader(path, limits);
  }
  const NiftiName named(path, s.gzipped);
  HANDKIN_RETURN_IF_ERROR(named.status);
  return volume_internal::ReadNiftiHeader(named.path, limits);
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
  out.bone_codes.assign(static_cast<size_t>(voxels), 0);
  std::unordered_map<int64_t, int64_t> unknown;
  int64_t fractional_at = -1;
  double fractional_value = 0;

  VisitTyped(raw.header.scalar_type, raw.data, [&](const auto* values) {
    using T = std::remove_cv_t<std::remove_pointer_t<decltype(values)>>;
    for (int64_t p = 0; p < voxels; ++p) {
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
            if (v != std::floor(v)) {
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
        uint8_t& slot = out.bone_codes[static_cast<size_t>(p)];
        if (slot == 0) slot = code;  // overlapping layers: the first layer's segment wins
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
  if (!unknown_sorted.empty() && !options.allow_unknown_labels) {
    return InvalidArgumentError(
        "labels-unknown",
        fmt::format("{}: label value(s) {} stand for no bone of the mapping {}; give a label "
                    "mapping that names them",
                    path, DescribeUnknown(unknown_sorted, static_cast<int64_t>(unknown.size())),
                    out.mapping.ToString()));
  }
  out.unknown_labels = std::move(unknown_sorted);

  for (uint8_t code : out.bone_codes) {
    if (code != 0) ++out.voxel_counts[code - 1];
  }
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

StatusOr<GreyVolume> ReadGreyVolume(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(RawVolume raw, LoadRaw(path, limits));
  if (raw.header.layers != 1) {
    return InvalidArgumentError(
        "volume-not-3d",
        fmt::format("{} has {} layers; a grey-value image must be 3-D", path, raw.header.layers));
  }
  GreyVolume out;
  out.grid = raw.header.grid;
  const int64_t n = out.grid.VoxelCount();
  out.values.resize(static_cast<size_t>(n));
  const bool scaled = raw.slope != 0.0 && (raw.slope != 1.0 || raw.intercept != 0.0);
  int64_t bad_at = -1;
  VisitTyped(raw.header.scalar_type, raw.data, [&](const auto* values) {
    for (int64_t p = 0; p < n; ++p) {
      const double v = scaled ? raw.slope * static_cast<double>(values[p]) + raw.intercept
                              : static_cast<double>(values[p]);
      if (!std::isfinite(v)) {
        bad_at = p;
        return;
      }
      out.values[static_cast<size_t>(p)] = static_cast<float>(v);
    }
  });
  if (bad_at >= 0) {
    return InvalidArgumentError(
        "image-values-invalid",
        fmt::format("{}: voxel {} holds a non-finite value (NaN or infinity)", path, bad_at));
  }
  return out;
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
