// NIfTI-1 and NIfTI-2: the header checked here on its raw bytes, then interpreted by
// libnifti2 (nifti_clib) from memory; the voxel data read by handkin itself, decompressed with
// libdeflate into a buffer of exactly the size the header promises.
//
// Reading the bytes here rather than through nifti_image_read means that nothing but the
// named file is ever opened (a NIfTI pair's .img is opened only where detached data is
// allowed), that absurd sizes are refused before anything is allocated, that a gzip stream
// which decompresses to more than promised is stopped there, and that a gzipped volume is
// decompressed about three times faster than zlib would.
#include <fcntl.h>
#include <fmt/format.h>
#include <libdeflate.h>
#include <nifti2_io.h>
#include <sys/mman.h>
#include <unistd.h>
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
using NiftiPtr = std::unique_ptr<nifti_image, NiftiFree>;

template <typename T>
T Load(std::string_view h, size_t offset, bool swap) {
  T v;
  std::memcpy(&v, h.data() + offset, sizeof(T));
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

// What the raw header bytes say, checked before libnifti2 interprets them.
struct RawHeaderFacts {
  int version = 0;
  bool swapped = false;
  bool pair = false;  // "ni1"/"ni2": the voxels are in a separate .img file
  std::array<int64_t, 8> dim{};
  int datatype = 0;
  std::array<double, 4> pixdim{};
  int64_t bytes_per_voxel = 0;
  int swap_size = 0;
  int64_t vox_offset = 0;
  double scl_slope = 0, scl_inter = 0;
};

StatusOr<RawHeaderFacts> CheckRawHeader(const std::string& path, std::string_view head) {
  RawHeaderFacts f;
  if (head.size() < 348) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} ends after {} bytes, inside its NIfTI header", path, head.size()));
  }
  const int32_t size_le = Load<int32_t>(head, 0, false);
  const int32_t size_be = Load<int32_t>(head, 0, true);
  double vox_offset = 0;
  if (size_le == 348 || size_be == 348) {
    f.swapped = size_le != 348;
    f.version = 1;
    const bool single = std::memcmp(head.data() + 344, "n+1", 4) == 0;
    f.pair = std::memcmp(head.data() + 344, "ni1", 4) == 0;
    if (!single && !f.pair) {
      return InvalidArgumentError(
          "volume-wrong-magic",
          fmt::format("{} has an Analyze 7.5 header without NIfTI magic: it carries no "
                      "orientation; convert it to NIfTI with its scanner orientation",
                      path));
    }
    for (int i = 0; i < 8; ++i) f.dim[i] = Load<int16_t>(head, 40 + 2 * i, f.swapped);
    f.datatype = Load<int16_t>(head, 70, f.swapped);
    for (int i = 0; i < 4; ++i) f.pixdim[i] = Load<float>(head, 76 + 4 * i, f.swapped);
    vox_offset = Load<float>(head, 108, f.swapped);
    f.scl_slope = Load<float>(head, 112, f.swapped);
    f.scl_inter = Load<float>(head, 116, f.swapped);
  } else if (size_le == 540 || size_be == 540) {
    f.swapped = size_le != 540;
    f.version = 2;
    if (head.size() < 540) {
      return InvalidArgumentError(
          "volume-truncated",
          fmt::format("{} ends after {} bytes, inside its NIfTI-2 header", path, head.size()));
    }
    const bool single = std::memcmp(head.data() + 4, "n+2\0", 4) == 0;
    f.pair = std::memcmp(head.data() + 4, "ni2\0", 4) == 0;
    if (!single && !f.pair) {
      return InvalidArgumentError("volume-wrong-magic",
                                  fmt::format("{} has a NIfTI-2 header size but no magic", path));
    }
    for (int i = 0; i < 8; ++i) f.dim[i] = Load<int64_t>(head, 16 + 8 * i, f.swapped);
    f.datatype = Load<int16_t>(head, 12, f.swapped);
    for (int i = 0; i < 4; ++i) f.pixdim[i] = Load<double>(head, 104 + 8 * i, f.swapped);
    vox_offset = static_cast<double>(Load<int64_t>(head, 168, f.swapped));
    f.scl_slope = Load<double>(head, 176, f.swapped);
    f.scl_inter = Load<double>(head, 184, f.swapped);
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
    if (!std::isfinite(f.pixdim[i]) || f.pixdim[i] <= 0.0) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("{}: voxel spacing pixdim[{}] = {} must be finite and positive", path, i,
                      f.pixdim[i]));
    }
  }
  // A single file's data starts after its header (and the 4 extension bytes); a pair's .img
  // at any offset. Beyond 2^40 it is no offset a real file has.
  const double min_offset = f.pair ? 0.0 : (f.version == 2 ? 544.0 : 352.0);
  if (!std::isfinite(vox_offset) || vox_offset < min_offset || vox_offset > 1099511627776.0 ||
      vox_offset != std::floor(vox_offset)) {
    return InvalidArgumentError(
        "volume-header-invalid",
        fmt::format("{}: vox_offset {} must be a whole number of bytes from {} (past the header)",
                    path, vox_offset, min_offset));
  }
  f.vox_offset = static_cast<int64_t>(vox_offset);
  // libnifti2 reads a non-finite scaling as "none"; such a header is broken, not unscaled.
  if (!std::isfinite(f.scl_slope) || !std::isfinite(f.scl_inter)) {
    return InvalidArgumentError("volume-header-invalid",
                                fmt::format("{}: scl_slope {} / scl_inter {} must be finite", path,
                                            f.scl_slope, f.scl_inter));
  }
  int nbyper = 0;
  nifti_datatype_sizes(f.datatype, &nbyper, &f.swap_size);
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

StatusOr<VolumeHeader> HeaderFromImage(const std::string& path, const nifti_image& nim,
                                       const RawHeaderFacts& facts, const VolumeLimits& limits) {
  VolumeHeader h;
  h.format = facts.version == 2 ? VolumeFormat::kNifti2 : VolumeFormat::kNifti1;
  HANDKIN_ASSIGN_OR_RETURN(h.scalar_type, ScalarTypeOfDatatype(nim.datatype));
  h.grid.dims = {nim.nx, nim.ny, nim.nz};
  HANDKIN_RETURN_IF_ERROR(CheckDimensions(h.grid.dims, limits).WithContext(path));
  HANDKIN_RETURN_IF_ERROR(
      CheckMemory(h.grid.VoxelCount(), 1, facts.bytes_per_voxel, limits).WithContext(path));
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
  // pixdim must agree with a sane grid even where the sform decides the transform: a header
  // that says 1e-30 mm is broken, whatever else it says.
  for (const double d : {nim.dx, nim.dy, nim.dz}) {
    if (!(std::abs(d) * to_mm >= 1e-3 && std::abs(d) * to_mm <= 1e4)) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("{}: voxel spacing pixdim {} mm must lie between 0.001 and 10000 mm", path,
                      d * to_mm));
    }
  }
  h.grid.index_to_scanner.topRows<3>() *= to_mm;
  HANDKIN_RETURN_IF_ERROR(CheckTransform(h.grid.index_to_scanner).WithContext(path));
  return h;
}

// libnifti2's interpretation of header bytes (it swaps them itself where needed).
StatusOr<NiftiPtr> ImageFromHeader(const std::string& path, std::string_view head,
                                   const RawHeaderFacts& facts) {
  QuietLibrary();
  // The name only tells libnifti2 what kind of file it is; it opens nothing here.
  const char* name = facts.pair ? "volume.hdr" : "volume.nii";
  NiftiPtr image;
  if (facts.version == 1) {
    nifti_1_header h;
    std::memcpy(&h, head.data(), sizeof(h));
    image.reset(nifti_convert_n1hdr2nim(h, name));
  } else {
    nifti_2_header h;
    std::memcpy(&h, head.data(), sizeof(h));
    image.reset(nifti_convert_n2hdr2nim(h, name));
  }
  if (!image) {
    return InvalidArgumentError("volume-header-invalid",
                                fmt::format("{}: libnifti2 could not interpret the header", path));
  }
  return image;
}

// Bytes that hold a volume: a file mapped copy-on-write (so that swapping bytes in place
// touches only the pages it changes), or a buffer that is not zero-filled first (it is
// overwritten whole). Zero-filling and copying a 60 MB image was half of its upload time.
class Bytes {
 public:
  static StatusOr<std::shared_ptr<Bytes>> Map(const std::string& path, int64_t max) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      return InvalidArgumentError("volume-unreadable",
                                  fmt::format("cannot open {}: {}", path, std::strerror(errno)));
    }
    const off_t size = ::lseek(fd, 0, SEEK_END);
    if (size <= 0 || size > max) {
      ::close(fd);
      if (size <= 0) return InvalidArgumentError("volume-truncated", path + " is empty");
      return InvalidArgumentError("volume-too-large",
                                  fmt::format("{} has {} bytes; at most {} are read", path,
                                              static_cast<int64_t>(size), max));
    }
    void* p =
        ::mmap(nullptr, static_cast<size_t>(size), PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
    ::close(fd);
    if (p == MAP_FAILED) return InvalidArgumentError("volume-unreadable", "cannot map " + path);
    ::madvise(p, static_cast<size_t>(size), MADV_SEQUENTIAL);
    auto b = std::make_shared<Bytes>();
    b->data_ = static_cast<char*>(p);
    b->size_ = static_cast<size_t>(size);
    b->mapped_ = true;
    return b;
  }
  static std::shared_ptr<Bytes> Allocate(size_t size) {
    auto b = std::make_shared<Bytes>();
    b->owned_.reset(new char[size]);
    b->data_ = b->owned_.get();
    b->size_ = size;
    return b;
  }
  Bytes() = default;
  Bytes(const Bytes&) = delete;
  Bytes& operator=(const Bytes&) = delete;
  ~Bytes() {
    if (mapped_) ::munmap(data_, size_);
  }
  char* data() { return data_; }
  size_t size() const { return size_; }
  std::string_view view() const { return {data_, size_}; }

 private:
  std::unique_ptr<char[]> owned_;
  char* data_ = nullptr;
  size_t size_ = 0;
  bool mapped_ = false;
};

// Every gzip member of `in`, decompressed into `out` (sized to what the header promises):
// a stream that would give more is stopped where the buffer ends.
Status Gunzip(const std::string& path, std::string_view in, Bytes& out) {
  struct Freer {
    void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
  };
  std::unique_ptr<libdeflate_decompressor, Freer> d(libdeflate_alloc_decompressor());
  if (!d) return InvalidArgumentError("volume-too-large", "no memory to decompress");
  size_t in_pos = 0, out_pos = 0;
  while (in_pos < in.size() && IsGzip(in.substr(in_pos)) && out_pos < out.size()) {
    size_t in_used = 0, out_used = 0;
    const libdeflate_result r = libdeflate_gzip_decompress_ex(
        d.get(), in.data() + in_pos, in.size() - in_pos, out.data() + out_pos, out.size() - out_pos,
        &in_used, &out_used);
    if (r == LIBDEFLATE_INSUFFICIENT_SPACE) {
      return InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("{} decompresses to more than the {} bytes its header promises", path,
                      out.size()));
    }
    if (r != LIBDEFLATE_SUCCESS) {
      return InvalidArgumentError(
          "volume-truncated",
          fmt::format("{}: the gzip data is truncated or corrupt after {} bytes", path, out_pos));
    }
    in_pos += in_used;
    out_pos += out_used;
  }
  if (out_pos < out.size()) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} holds {} bytes of header and voxel data; its header promises {}", path,
                    out_pos, out.size()));
  }
  return Status::Ok();
}

// The most a deflate stream expands: 258 bytes from 2 bits.
constexpr int64_t kMaxDeflateRatio = 1032;

}  // namespace

StatusOr<NiftiHead> ParseNiftiHeader(const std::string& path, std::string_view head,
                                     const VolumeLimits& limits) {
  NiftiHead out;
  HANDKIN_ASSIGN_OR_RETURN(const RawHeaderFacts facts, CheckRawHeader(path, head));
  if (facts.pair && !limits.allow_detached_data) {
    return InvalidArgumentError(
        "volume-detached-data",
        fmt::format("{} is the header of a NIfTI pair (.hdr/.img) whose voxels are in another "
                    "file; send a single .nii or .nii.gz file",
                    path));
  }
  HANDKIN_ASSIGN_OR_RETURN(const NiftiPtr image, ImageFromHeader(path, head, facts));
  HANDKIN_ASSIGN_OR_RETURN(out.header, HeaderFromImage(path, *image, facts, limits));
  out.data_offset = facts.vox_offset;
  out.data_bytes = out.header.grid.VoxelCount() * facts.bytes_per_voxel;
  // A gzipped file is decompressed from its first byte: the bytes before the voxels count
  // against the budget too (a 20 GB vox_offset of zeros compresses to 20 MB).
  if (!facts.pair &&
      out.data_offset + out.data_bytes + 4 * out.header.grid.VoxelCount() > limits.max_bytes) {
    return InvalidArgumentError(
        "volume-too-large",
        fmt::format("{}: vox_offset {} and {} bytes of voxels need more than the limit of {} MiB",
                    path, out.data_offset, out.data_bytes, limits.max_bytes >> 20));
  }
  // Typed reads of the voxels need them aligned to their size.
  if (!facts.pair && facts.bytes_per_voxel > 0 && out.data_offset % facts.bytes_per_voxel != 0) {
    return InvalidArgumentError(
        "volume-header-invalid",
        fmt::format("{}: vox_offset {} is not a multiple of the voxel size ({} bytes)", path,
                    out.data_offset, facts.bytes_per_voxel));
  }
  out.pair = facts.pair;
  out.swap_size = facts.swapped ? facts.swap_size : 0;
  out.slope = image->scl_slope;
  out.intercept = image->scl_inter;
  return out;
}

Status CheckNiftiDataFits(const std::string& path, const NiftiHead& h, int64_t file_size,
                          bool gzipped) {
  const int64_t needed = h.data_offset + h.data_bytes;
  const int64_t most = gzipped ? file_size * kMaxDeflateRatio : file_size;
  if (most < needed) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} holds {} bytes{}; its header promises {} bytes of header and voxel data",
                    path, file_size, gzipped ? " of gzip data (at most 1032 times as many)" : "",
                    needed));
  }
  return Status::Ok();
}

StatusOr<RawVolume> LoadNifti(const std::string& path, const VolumeLimits& limits) {
  std::string head_bytes;
  {
    // The header first (decompressed if need be), so that nothing large is read for a bad one.
    gzFile f = gzopen(path.c_str(), "rb");
    if (!f) return InvalidArgumentError("volume-unreadable", fmt::format("cannot open {}", path));
    head_bytes.resize(544);
    const int got = gzread(f, head_bytes.data(), static_cast<unsigned>(head_bytes.size()));
    gzclose(f);
    head_bytes.resize(got > 0 ? static_cast<size_t>(got) : 0);
  }
  HANDKIN_ASSIGN_OR_RETURN(const NiftiHead h, ParseNiftiHeader(path, head_bytes, limits));
  if (h.pair) return LoadNiftiPair(path, h, limits);
  std::error_code ec;
  const int64_t file_size = static_cast<int64_t>(std::filesystem::file_size(path, ec));
  if (ec) return InvalidArgumentError("volume-unreadable", fmt::format("cannot read {}", path));
  HANDKIN_ASSIGN_OR_RETURN(std::shared_ptr<Bytes> bytes,
                           Bytes::Map(path, std::max<int64_t>(limits.max_bytes, 1 << 20)));
  const bool gzipped = IsGzip(bytes->view());
  HANDKIN_RETURN_IF_ERROR(CheckNiftiDataFits(path, h, file_size, gzipped));
  if (gzipped) {
    auto plain = Bytes::Allocate(static_cast<size_t>(h.data_offset + h.data_bytes));
    HANDKIN_RETURN_IF_ERROR(Gunzip(path, bytes->view(), *plain));
    bytes = std::move(plain);
  }
  RawVolume raw;
  raw.header = h.header;
  char* data = bytes->data() + h.data_offset;
  if (h.swap_size > 1) {
    nifti_swap_Nbytes(h.data_bytes / h.swap_size, h.swap_size, data);
  }
  raw.slope = h.slope;
  raw.intercept = h.intercept;
  raw.data = data;
  raw.owner = std::move(bytes);
  return raw;
}

// A .hdr/.img pair from the command line (never from an upload): libnifti2 finds the .img.
StatusOr<RawVolume> LoadNiftiPair(const std::string& path, const NiftiHead& h,
                                  const VolumeLimits&) {
  QuietLibrary();
  NiftiPtr image(nifti_image_read(path.c_str(), 0));
  if (!image) {
    return InvalidArgumentError(
        "volume-header-invalid",
        fmt::format("{}: libnifti2 could not open the pair (a header must be named .hdr)", path));
  }
  if (nifti_image_load(image.get()) != 0 || image->data == nullptr) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{}: the voxel data could not be read in full ({} bytes expected); the file "
                    "is truncated or corrupt",
                    path, h.data_bytes));
  }
  RawVolume raw;
  raw.header = h.header;
  raw.slope = image->scl_slope;
  raw.intercept = image->scl_inter;
  raw.data = image->data;
  raw.owner = std::shared_ptr<nifti_image>(image.release(), NiftiFree());
  return raw;
}

}  // namespace handkin::volume_internal
