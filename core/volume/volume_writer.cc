// Writing NIfTI (libnifti2) and NRRD (teem). Files are written under a temporary name in
// the target directory and renamed into place, so a reader never sees half a file.
#include <fmt/format.h>
#include <libdeflate.h>
#include <nifti2_io.h>
#include <teem/nrrd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <mutex>

#include "core/hand/label_mapping.h"
#include "core/volume/volume.h"

namespace handkin {
namespace {

template <typename T>
struct Types;
template <>
struct Types<uint8_t> {
  static constexpr int kNifti = DT_UINT8;
  static constexpr int kNrrd = nrrdTypeUChar;
};
template <>
struct Types<int8_t> {
  static constexpr int kNifti = DT_INT8;
  static constexpr int kNrrd = nrrdTypeChar;
};
template <>
struct Types<uint16_t> {
  static constexpr int kNifti = DT_UINT16;
  static constexpr int kNrrd = nrrdTypeUShort;
};
template <>
struct Types<int16_t> {
  static constexpr int kNifti = DT_INT16;
  static constexpr int kNrrd = nrrdTypeShort;
};
template <>
struct Types<int32_t> {
  static constexpr int kNifti = DT_INT32;
  static constexpr int kNrrd = nrrdTypeInt;
};
template <>
struct Types<float> {
  static constexpr int kNifti = DT_FLOAT32;
  static constexpr int kNrrd = nrrdTypeFloat;
};
template <>
struct Types<double> {
  static constexpr int kNifti = DT_FLOAT64;
  static constexpr int kNrrd = nrrdTypeDouble;
};

// "<dir>/.<name>.tmp<pid>-<n><ending>": same directory (so rename is atomic), same ending (the
// libraries pick compression from it).
std::string TemporaryPathFor(const std::string& path, std::string_view ending) {
  static std::atomic<int> counter{0};
  const std::filesystem::path p(path);
  std::string stem = p.filename().string();
  stem.resize(stem.size() - ending.size());
  return (p.parent_path() / fmt::format(".{}.tmp{}-{}{}", stem, getpid(), counter++, ending))
      .string();
}

Status CommitTemporary(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return UnavailableError("volume-write-failed",
                            fmt::format("cannot rename {} to {}: {}", tmp, path, ec.message()));
  }
  return Status::Ok();
}

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

template <typename T>
Status CheckDataSize(const Grid& grid, std::span<const T> data, int64_t layers) {
  if (static_cast<int64_t>(data.size()) != grid.VoxelCount() * layers) {
    return InvalidArgumentError("volume-write-invalid",
                                fmt::format("{} values given for {} voxels x {} layers",
                                            data.size(), grid.VoxelCount(), layers));
  }
  return Status::Ok();
}

// Writes the parts one after another; with level > 0 as gzip (libdeflate), in members of at
// most 32 MiB so memory stays bounded. Concatenated gzip members are one valid gzip stream
// (RFC 1952), which zlib, libnifti2, nibabel and ITK all read.
bool WriteFileMaybeGzipped(const std::string& path,
                           std::initializer_list<std::span<const char>> parts, int level) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  bool ok = true;
  if (level <= 0) {
    for (const auto& part : parts)
      ok = ok && std::fwrite(part.data(), 1, part.size(), f) == part.size();
  } else {
    libdeflate_compressor* c = libdeflate_alloc_compressor(std::clamp(level, 1, 12));
    constexpr size_t kMember = size_t{32} << 20;
    std::vector<char> in, out;
    in.reserve(kMember);
    auto flush = [&] {
      out.resize(libdeflate_gzip_compress_bound(c, in.size()));
      const size_t n = libdeflate_gzip_compress(c, in.data(), in.size(), out.data(), out.size());
      ok = ok && n > 0 && std::fwrite(out.data(), 1, n, f) == n;
      in.clear();
    };
    for (const auto& part : parts) {
      for (size_t pos = 0; pos < part.size();) {
        const size_t take = std::min(kMember - in.size(), part.size() - pos);
        in.insert(in.end(), part.data() + pos, part.data() + pos + take);
        pos += take;
        if (in.size() == kMember) flush();
      }
    }
    if (!in.empty()) flush();
    libdeflate_free_compressor(c);
  }
  ok = std::fclose(f) == 0 && ok;
  return ok;
}

std::mutex& NrrdWriteMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

template <typename T>
Status WriteNifti(const std::string& path, const Grid& grid, std::span<const T> data,
                  const NiftiWriteOptions& options) {
  HANDKIN_RETURN_IF_ERROR(CheckDataSize(grid, data, 1));
  const std::string_view ending = EndsWith(path, ".nii.gz") ? ".nii.gz" : ".nii";
  if (!EndsWith(path, ending)) {
    return InvalidArgumentError(
        "volume-write-invalid",
        fmt::format("{}: a NIfTI file name must end in .nii or .nii.gz", path));
  }
  const int64_t dims[8] = {3, grid.dims[0], grid.dims[1], grid.dims[2], 1, 1, 1, 1};
  nifti_image* nim = nifti_make_new_nim(dims, Types<T>::kNifti, 0);
  if (!nim) return InternalError("libnifti2 could not create an image header");

  nim->nifti_type = options.version == 2 ? NIFTI_FTYPE_NIFTI2_1 : NIFTI_FTYPE_NIFTI1_1;
  nim->xyz_units = NIFTI_UNITS_MM;
  nim->sform_code = NIFTI_XFORM_SCANNER_ANAT;
  nim->qform_code = NIFTI_XFORM_SCANNER_ANAT;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) nim->sto_xyz.m[r][c] = grid.index_to_scanner(r, c);
  }
  nim->sto_ijk = nifti_dmat44_inverse(nim->sto_xyz);
  // The qform can only hold a rotation, spacings and a flip: the nearest such transform.
  nifti_dmat44_to_quatern(nim->sto_xyz, &nim->quatern_b, &nim->quatern_c, &nim->quatern_d,
                          &nim->qoffset_x, &nim->qoffset_y, &nim->qoffset_z, &nim->dx, &nim->dy,
                          &nim->dz, &nim->qfac);
  nim->pixdim[0] = nim->qfac;
  nim->pixdim[1] = nim->dx;
  nim->pixdim[2] = nim->dy;
  nim->pixdim[3] = nim->dz;
  nim->qto_xyz =
      nifti_quatern_to_dmat44(nim->quatern_b, nim->quatern_c, nim->quatern_d, nim->qoffset_x,
                              nim->qoffset_y, nim->qoffset_z, nim->dx, nim->dy, nim->dz, nim->qfac);
  nim->qto_ijk = nifti_dmat44_inverse(nim->qto_xyz);
  std::snprintf(nim->descrip, sizeof(nim->descrip), "%s", options.description.c_str());
  nim->data = const_cast<T*>(data.data());  // read by the header conversion, not modified

  // The header comes from libnifti2; header, extension flag and data are written here
  // because libnifti2 3.0.1 writes single-file NIfTI-2 with its data over its header, and
  // because libdeflate compresses three times faster than the zlib its writer uses.
  const bool nifti2 = options.version == 2;
  nifti_1_header h1;
  nifti_2_header h2;
  const int converted =
      nifti2 ? nifti_convert_nim2n2hdr(nim, &h2) : nifti_convert_nim2n1hdr(nim, &h1);
  nim->data = nullptr;  // not ours to free
  nifti_image_free(nim);
  if (converted != 0) return InternalError("libnifti2 could not build the NIfTI header");
  const size_t header_bytes = nifti2 ? sizeof(h2) : sizeof(h1);
  const int64_t vox_offset = nifti2 ? 544 : 352;  // header + 4-byte extension flag, 16-aligned
  if (nifti2) {
    h2.vox_offset = vox_offset;
    std::memcpy(h2.magic, "n+2\0\r\n\032\n", 8);
  } else {
    h1.vox_offset = static_cast<float>(vox_offset);
    std::memcpy(h1.magic, "n+1", 4);
  }

  const std::string tmp = TemporaryPathFor(path, ending);
  std::vector<char> head(static_cast<size_t>(vox_offset), 0);  // header, extension flag, padding
  std::memcpy(head.data(), nifti2 ? static_cast<const void*>(&h2) : static_cast<const void*>(&h1),
              header_bytes);
  const bool wrote = WriteFileMaybeGzipped(
      tmp,
      {std::span<const char>(head),
       std::span<const char>(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T))},
      ending == ".nii.gz" ? options.compression_level : 0);
  if (!wrote) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return UnavailableError("volume-write-failed", fmt::format("could not write {}", path));
  }
  return CommitTemporary(tmp, path);
}

template <typename T>
Status WriteNrrd(const std::string& path, const Grid& grid, std::span<const T> data,
                 const NrrdWriteOptions& options) {
  HANDKIN_RETURN_IF_ERROR(CheckDataSize(grid, data, options.layers));
  if (!EndsWith(path, ".nrrd")) {
    return InvalidArgumentError("volume-write-invalid",
                                fmt::format("{}: an NRRD file name must end in .nrrd", path));
  }
  const bool layered = options.layers > 1;
  const unsigned dim = layered ? 4 : 3;
  size_t sizes[4];
  unsigned a = 0;
  if (layered) sizes[a++] = static_cast<size_t>(options.layers);
  for (int i = 0; i < 3; ++i) sizes[a++] = static_cast<size_t>(grid.dims[i]);

  const Eigen::Vector3d flip = options.lps ? Eigen::Vector3d(-1, -1, 1) : Eigen::Vector3d(1, 1, 1);
  double directions[NRRD_DIM_MAX][NRRD_SPACE_DIM_MAX];
  int kinds[NRRD_DIM_MAX];
  a = 0;
  if (layered) {
    for (double& d : directions[a]) d = AIR_NAN;
    kinds[a++] = nrrdKindList;
  }
  for (int i = 0; i < 3; ++i, ++a) {
    for (int r = 0; r < NRRD_SPACE_DIM_MAX; ++r) {
      directions[a][r] = r < 3 ? flip[r] * grid.index_to_scanner(r, i) : AIR_NAN;
    }
    kinds[a] = nrrdKindDomain;
  }
  double origin[NRRD_SPACE_DIM_MAX];
  for (int r = 0; r < 3; ++r) origin[r] = flip[r] * grid.index_to_scanner(r, 3);

  const std::string tmp = TemporaryPathFor(path, ".nrrd");
  std::string error;
  {
    std::lock_guard lock(NrrdWriteMutex());
    Nrrd* n = nrrdNew();
    NrrdIoState* nio = nrrdIoStateNew();
    bool failed = nrrdWrap_nva(n, const_cast<T*>(data.data()), Types<T>::kNrrd, dim, sizes) != 0;
    failed = failed || nrrdSpaceSet(n, options.lps ? nrrdSpaceLeftPosteriorSuperior
                                                   : nrrdSpaceRightAnteriorSuperior) != 0;
    if (!failed) {
      nrrdSpaceOriginSet(n, origin);
      nrrdAxisInfoSet_nva(n, nrrdAxisInfoSpaceDirection, directions);
      nrrdAxisInfoSet_nva(n, nrrdAxisInfoKind, kinds);
      for (const auto& [k, v] : options.key_values) nrrdKeyValueAdd(n, k.c_str(), v.c_str());
      nio->encoding = options.gzip ? nrrdEncodingGzip : nrrdEncodingRaw;
      failed = nrrdSave(tmp.c_str(), n, nio) != 0;
    }
    if (failed) {
      char* err = biffGetDone(NRRD);
      error = err ? err : "unknown error";
      free(err);
    }
    nrrdIoStateNix(nio);
    nrrdNix(n);  // leaves the caller's data alone
  }
  if (!error.empty()) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return UnavailableError("volume-write-failed",
                            fmt::format("could not write {}: {}", path, error));
  }
  return CommitTemporary(tmp, path);
}

Status WriteLabelVolumeNifti(const std::string& path, const LabelVolume& volume,
                             const LabelMapping& mapping, const NiftiWriteOptions& options) {
  int64_t max_label = 0;
  for (const auto& b : AllBones())
    max_label = std::max(max_label, mapping.LabelOf(b.bone).value_or(0));
  auto write = [&](auto zero) -> Status {
    using T = decltype(zero);
    std::vector<T> values(volume.bone_codes.size());
    for (size_t i = 0; i < values.size(); ++i) {
      const auto bone = LabelVolume::BoneOfCode(volume.bone_codes[i]);
      values[i] = bone ? static_cast<T>(mapping.LabelOf(*bone).value_or(0)) : T{0};
    }
    return WriteNifti<T>(path, volume.grid, values, options);
  };
  if (max_label <= 255) return write(uint8_t{0});
  if (max_label <= kMaxLabelValue) return write(uint16_t{0});
  return InvalidArgumentError(
      "labels-mapping-invalid",
      fmt::format("label values above {} cannot be written", kMaxLabelValue));
}

#define HANDKIN_INSTANTIATE_WRITERS(T)                                               \
  template Status WriteNifti<T>(const std::string&, const Grid&, std::span<const T>, \
                                const NiftiWriteOptions&);                           \
  template Status WriteNrrd<T>(const std::string&, const Grid&, std::span<const T>,  \
                               const NrrdWriteOptions&);
HANDKIN_INSTANTIATE_WRITERS(uint8_t)
HANDKIN_INSTANTIATE_WRITERS(int8_t)
HANDKIN_INSTANTIATE_WRITERS(uint16_t)
HANDKIN_INSTANTIATE_WRITERS(int16_t)
HANDKIN_INSTANTIATE_WRITERS(int32_t)
HANDKIN_INSTANTIATE_WRITERS(float)
HANDKIN_INSTANTIATE_WRITERS(double)
#undef HANDKIN_INSTANTIATE_WRITERS

}  // namespace handkin
