// NIfTI-1 and NIfTI-2 through libnifti2 (nifti_clib).
//
// The header is checked here before the library sees it, so that every problem gets a
// precise message (the library only prints to stderr and returns NULL) and absurd sizes are
// refused before anything is allocated.
#include <fmt/format.h>
#include <nifti2_io.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "core/volume/raw_volume.h"

namespace handkin::volume_internal {
namespace {

void QuietLibrary() {
  static std::once_flag once;
  std::call_once(once, [] { nifti_set_debug_level(0); });
}

struct NiftiFree {
  void operator()(nifti_image* p) const {
    if (p) nifti_image_free(p);
  }
};

// The first bytes of the file, decompressed if it is gzipped.
struct Head {
  std::vector<uint8_t> bytes;
  bool gzipped = false;
  int64_t file_size = 0;
};

StatusOr<Head> ReadHead(const std::string& path, size_t n) {
  std::error_code ec;
  Head head;
  head.file_size = static_cast<int64_t>(std::filesystem::file_size(path, ec));
  if (ec) {
    return InvalidArgumentError("volume-unreadable",
                                fmt::format("cannot read {}: {}", path, ec.message()));
  }
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return InvalidArgumentError("volume-unreadable", fmt::format("cannot open {}", path));
  head.bytes.resize(n);
  const int got = gzread(f, head.bytes.data(), static_cast<unsigned>(n));
  head.gzipped = gzdirect(f) == 0;
  gzclose(f);
  head.bytes.resize(got > 0 ? static_cast<size_t>(got) : 0);
  return head;
}

template <typename T>
T Load(const Head& h, size_t offset, bool swap) {
  T v;
  std::memcpy(&v, h.bytes.data() + offset, sizeof(T));
  if (swap) {
    auto* b = reinterpret_cast<uint8_t*>(&v);
    std::reverse(b, b + sizeof(T));
  }
  return v;
}

StatusOr<ScalarType> ScalarTypeOfDatatype(int datatype) {
  switch (datatype) {
    case DT_UINT8: return ScalarType::kUInt8;
    case DT_INT8: return ScalarType::kInt8;
    case DT_UINT16: return ScalarType::kUInt16;
    case DT_INT16: return ScalarType::kInt16;
    case DT_UINT32: return ScalarType::kUInt32;
    case DT_INT32: return ScalarType::kInt32;
    case DT_UINT64: return ScalarType::kUInt64;
    case DT_INT64: return ScalarType::kInt64;
    case DT_FLOAT32: return ScalarType::kFloat32;
    case DT_FLOAT64: return ScalarType::kFloat64;
    default: break;
  }
  const char* name = nifti_datatype_string(datatype);
  return InvalidArgumentError(
      "volume-type-unsupported",
      fmt::format("NIfTI datatype {} ({}) is not a scalar type handkin can read", datatype,
                  name ? name : "unknown"));
}

// What the raw header bytes say, checked before libnifti2 parses them.
struct RawHeaderFacts {
  int version = 0;
  std::array<int64_t, 8> dim{};
  int datatype = 0;
  std::array<double, 4> pixdim{};
  int64_t bytes_per_voxel = 0;
  double vox_offset = 0;
};

StatusOr<RawHeaderFacts> CheckRawHeader(const std::string& path, const Head& head) {
  RawHeaderFacts f;
  if (head.bytes.size() < 348) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} ends after {} bytes, inside its NIfTI header", path, head.bytes.size()));
  }
  const int32_t size_le = Load<int32_t>(head, 0, false);
  const int32_t size_be = Load<int32_t>(head, 0, true);
  bool swap = false;
  if (size_le == 348 || size_be == 348) {
    swap = size_le != 348;
    f.version = 1;
    if (std::memcmp(head.bytes.data() + 344, "n+1", 4) != 0 &&
        std::memcmp(head.bytes.data() + 344, "ni1", 4) != 0) {
      return InvalidArgumentError(
          "volume-wrong-magic",
          fmt::format("{} has an Analyze 7.5 header without NIfTI magic: it carries no "
                      "orientation; convert it to NIfTI with its scanner orientation",
                      path));
    }
    for (int i = 0; i < 8; ++i) f.dim[i] = Load<int16_t>(head, 40 + 2 * i, swap);
    f.datatype = Load<int16_t>(head, 70, swap);
    for (int i = 0; i < 4; ++i) f.pixdim[i] = Load<float>(head, 76 + 4 * i, swap);
    f.vox_offset = Load<float>(head, 108, swap);
  } else if (size_le == 540 || size_be == 540) {
    swap = size_le != 540;
    f.version = 2;
    if (head.bytes.size() < 540) {
      return InvalidArgumentError(
          "volume-truncated", fmt::format("{} ends after {} bytes, inside its NIfTI-2 header", path,
                                          head.bytes.size()));
    }
    for (int i = 0; i < 8; ++i) f.dim[i] = Load<int64_t>(head, 16 + 8 * i, swap);
    f.datatype = Load<int16_t>(head, 12, swap);
    for (int i = 0; i < 4; ++i) f.pixdim[i] = Load<double>(head, 104 + 8 * i, swap);
    f.vox_offset = static_cast<double>(Load<int64_t>(head, 168, swap));
  } else {
    return InvalidArgumentError(
        "volume-wrong-magic",
        fmt::format("{} is not a NIfTI file (header size {})", path, size_le));
  }

  if (f.dim[0] < 3 || f.dim[0] > 7) {
    return InvalidArgumentError(
        "volume-not-3d",
        fmt::format("{} has {} dimension(s); a volume must have 3", path, f.dim[0]));
  }
  for (int i = 1; i <= f.dim[0]; ++i) {
    if (f.dim[i] <= 0) {
      return InvalidArgumentError("volume-header-invalid",
                                  fmt::format("{}: dimension {} has size {}", path, i, f.dim[i]));
    }
  }
  for (int i = 4; i <= f.dim[0]; ++i) {
    if (f.dim[i] > 1) {
      return InvalidArgumentError(
          "volume-not-3d",
          fmt::format("{} is {}-D ({} values along dimension {}); a volume must be 3-D", path,
                      f.dim[0], f.dim[i], i));
    }
  }
  HANDKIN_RETURN_IF_ERROR(ScalarTypeOfDatatype(f.datatype).status().WithContext(path));
  // libnifti2 quietly replaces a zero spacing by 1, so it is checked on the raw bytes.
  for (int i = 1; i <= 3; ++i) {
    if (!std::isfinite(f.pixdim[i]) || f.pixdim[i] == 0.0) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("{}: voxel spacing pixdim[{}] = {} must be finite and non-zero", path, i,
                      f.pixdim[i]));
    }
  }
  int nbyper = 0;
  int swapsize = 0;
  nifti_datatype_sizes(f.datatype, &nbyper, &swapsize);
  f.bytes_per_voxel = nbyper;
  return f;
}

double UnitsToMillimetres(int xyz_units) {
  switch (XYZT_TO_SPACE(xyz_units)) {
    case NIFTI_UNITS_METER: return 1000.0;
    case NIFTI_UNITS_MICRON: return 0.001;
    default: return 1.0;  // NIFTI_UNITS_MM, or unknown: millimetres by convention
  }
}

Eigen::Matrix4d ToEigen(const nifti_dmat44& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) e(r, c) = m.m[r][c];
  }
  return e;
}

StatusOr<VolumeHeader> HeaderFromImage(const std::string& path, const nifti_image& nim, int version,
                                       const VolumeLimits& limits) {
  VolumeHeader h;
  h.format = version == 2 ? VolumeFormat::kNifti2 : VolumeFormat::kNifti1;
  HANDKIN_ASSIGN_OR_RETURN(h.scalar_type, ScalarTypeOfDatatype(nim.datatype));
  h.grid.dims = {nim.nx, nim.ny, nim.nz};
  HANDKIN_RETURN_IF_ERROR(CheckDimensions(h.grid.dims, limits).WithContext(path));
  if (nim.sform_code > 0) {
    h.grid.index_to_scanner = ToEigen(nim.sto_xyz);
    h.orientation_source = "sform";
  } else if (nim.qform_code > 0) {
    h.grid.index_to_scanner = ToEigen(nim.qto_xyz);
    h.orientation_source = "qform";
  } else {
    return InvalidArgumentError(
        "volume-orientation-missing",
        fmt::format("{}: sform_code and qform_code are both 0, so the voxels have no position "
                    "in the scanner frame; export the volume with its orientation",
                    path));
  }
  const double to_mm = UnitsToMillimetres(nim.xyz_units);
  h.grid.index_to_scanner.topRows<3>() *= to_mm;
  HANDKIN_RETURN_IF_ERROR(CheckTransform(h.grid.index_to_scanner).WithContext(path));
  return h;
}

struct OpenedNifti {
  std::unique_ptr<nifti_image, NiftiFree> image;
  RawHeaderFacts facts;
  Head head;
};

StatusOr<OpenedNifti> OpenNifti(const std::string& path) {
  QuietLibrary();
  OpenedNifti opened;
  HANDKIN_ASSIGN_OR_RETURN(opened.head, ReadHead(path, 540));
  HANDKIN_ASSIGN_OR_RETURN(opened.facts, CheckRawHeader(path, opened.head));
  opened.image.reset(nifti_image_read(path.c_str(), 0));
  if (!opened.image) {
    return InvalidArgumentError(
        "volume-header-invalid",
        fmt::format("{}: libnifti2 could not parse the header (a NIfTI file must be named "
                    ".nii or .nii.gz)",
                    path));
  }
  return opened;
}

}  // namespace

StatusOr<VolumeHeader> ReadNiftiHeader(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(OpenedNifti opened, OpenNifti(path));
  return HeaderFromImage(path, *opened.image, opened.facts.version, limits);
}

StatusOr<RawVolume> LoadNifti(const std::string& path, const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(OpenedNifti opened, OpenNifti(path));
  RawVolume raw;
  HANDKIN_ASSIGN_OR_RETURN(raw.header,
                           HeaderFromImage(path, *opened.image, opened.facts.version, limits));
  const int64_t data_bytes = raw.header.grid.VoxelCount() * opened.facts.bytes_per_voxel;
  const bool single_file = opened.image->nifti_type == NIFTI_FTYPE_NIFTI1_1 ||
                           opened.image->nifti_type == NIFTI_FTYPE_NIFTI2_1;
  if (single_file && !opened.head.gzipped &&
      opened.head.file_size < static_cast<int64_t>(opened.facts.vox_offset) + data_bytes) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} holds {} bytes of voxel data; its header promises {}", path,
                    std::max<int64_t>(
                        0, opened.head.file_size - static_cast<int64_t>(opened.facts.vox_offset)),
                    data_bytes));
  }
  if (nifti_image_load(opened.image.get()) != 0 || opened.image->data == nullptr) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{}: the voxel data could not be read in full ({} bytes expected); the file "
                    "is truncated or corrupt",
                    path, data_bytes));
  }
  raw.slope = opened.image->scl_slope;
  raw.intercept = opened.image->scl_inter;
  raw.data = opened.image->data;
  raw.owner = std::shared_ptr<nifti_image>(opened.image.release(), NiftiFree());
  return raw;
}

}  // namespace handkin::volume_internal
