// NRRD (and 3D Slicer's .seg.nrrd) through teem.
//
// teem keeps its error messages in a process-wide "biff" store that is not thread-safe, so
// every call into teem holds one mutex. The header is read first with skipData, checked,
// and only then is the data loaded.
#include <fmt/format.h>
#include <teem/nrrd.h>

#include <cmath>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <set>
#include <string_view>

#include "core/util/utf8.h"
#include "core/volume/raw_volume.h"

namespace handkin::volume_internal {
namespace {

std::mutex& TeemMutex() {
  static std::mutex m;
  return m;
}

// Takes teem's accumulated error text (caller holds the mutex) as one line.
std::string TakeTeemError() {
  char* err = biffGetDone(NRRD);
  std::string text = err ? err : "";
  free(err);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  // teem prefixes each nested call with "[nrrd] name: "; keep the innermost, most specific.
  const size_t last = text.rfind("[nrrd]");
  if (last != std::string::npos && last > 0) text = text.substr(last);
  for (char& c : text) {
    if (c == '\n') c = ' ';
  }
  return text;
}

struct NrrdNuker {
  void operator()(Nrrd* n) const {
    if (n) nrrdNuke(n);
  }
};
using NrrdPtr = std::unique_ptr<Nrrd, NrrdNuker>;

StatusOr<ScalarType> ScalarTypeOfNrrd(int type) {
  switch (type) {
    case nrrdTypeUChar: return ScalarType::kUInt8;
    case nrrdTypeChar: return ScalarType::kInt8;
    case nrrdTypeUShort: return ScalarType::kUInt16;
    case nrrdTypeShort: return ScalarType::kInt16;
    case nrrdTypeUInt: return ScalarType::kUInt32;
    case nrrdTypeInt: return ScalarType::kInt32;
    case nrrdTypeULLong: return ScalarType::kUInt64;
    case nrrdTypeLLong: return ScalarType::kInt64;
    case nrrdTypeFloat: return ScalarType::kFloat32;
    case nrrdTypeDouble: return ScalarType::kFloat64;
    default: break;
  }
  return InvalidArgumentError(
      "volume-type-unsupported",
      fmt::format("NRRD type {} is not a scalar type handkin can read", type));
}

StatusOr<double> UnitToMillimetres(const char* unit) {
  const std::string_view u = unit ? unit : "";
  if (u.empty() || u == "mm" || u == "millimeter" || u == "millimetre") return 1.0;
  if (u == "m" || u == "meter" || u == "metre") return 1000.0;
  if (u == "um" || u == "micron" || u == "\xC2\xB5m") return 0.001;
  if (u == "cm") return 10.0;
  return InvalidArgumentError("volume-header-invalid",
                              fmt::format("space unit '{}' is not a length handkin knows", u));
}

// Converts the named space to RAS: the sign flips to apply to x and y.
StatusOr<Eigen::Vector3d> ToRasFlips(int space) {
  switch (space) {
    case nrrdSpaceRightAnteriorSuperior:
    case nrrdSpaceRightAnteriorSuperiorTime:
    case nrrdSpaceScannerXYZ:
    case nrrdSpaceScannerXYZTime:
    case nrrdSpace3DRightHanded:
    case nrrdSpace3DRightHandedTime:
    case nrrdSpaceUnknown:  // "space dimension: 3" without a name
      return Eigen::Vector3d(1, 1, 1);
    case nrrdSpaceLeftPosteriorSuperior:
    case nrrdSpaceLeftPosteriorSuperiorTime: return Eigen::Vector3d(-1, -1, 1);
    case nrrdSpaceLeftAnteriorSuperior:
    case nrrdSpaceLeftAnteriorSuperiorTime: return Eigen::Vector3d(-1, 1, 1);
    default: break;
  }
  return InvalidArgumentError(
      "volume-orientation-missing",
      fmt::format("NRRD space '{}' is not a right-handed 3-D anatomical space",
                  airEnumStr(nrrdSpace, space)));
}

std::string SpaceName(int space) {
  if (space == nrrdSpaceUnknown) return "unnamed space";
  return airEnumStr(nrrdSpace, space);
}

std::optional<std::string> KeyValue(const Nrrd& n, const std::string& key) {
  char* v = nrrdKeyValueGet(&n, key.c_str());
  if (!v) return std::nullopt;
  std::string out = v;
  free(v);
  return out;
}

// Slicer's "Segment<i>_Name", "Segment<i>_LabelValue", "Segment<i>_Layer".
StatusOr<std::vector<SegmentInfo>> SlicerSegments(const std::string& path, const Nrrd& n,
                                                  int64_t layers) {
  std::vector<SegmentInfo> segments;
  for (int i = 0;; ++i) {
    const std::string prefix = fmt::format("Segment{}_", i);
    auto name = KeyValue(n, prefix + "Name");
    if (!name) break;
    SegmentInfo s;
    s.name = ValidUtf8(*name);  // header bytes are no text until checked
    s.label_value = 1;
    s.layer = layers > 1 && !KeyValue(n, prefix + "Layer") ? i : 0;
    for (auto [field, target] : {std::pair{"LabelValue", &s.label_value}, {"Layer", &s.layer}}) {
      if (auto text = KeyValue(n, prefix + field)) {
        char* end = nullptr;
        const long long v = std::strtoll(text->c_str(), &end, 10);
        if (end == text->c_str() || *end != '\0' || v < 0) {
          return InvalidArgumentError("volume-header-invalid",
                                      fmt::format("{}: {}{} = '{}' is not a non-negative integer",
                                                  path, prefix, field, *text));
        }
        *target = v;
      }
    }
    if (s.layer >= layers) {
      return InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("{}: segment '{}' is in layer {} but the file has {} layer(s)", path, s.name,
                      s.layer, layers));
    }
    segments.push_back(std::move(s));
  }
  return segments;
}

// Interprets a loaded (or header-only) nrrd. Caller holds the teem mutex.
StatusOr<VolumeHeader> HeaderFromNrrd(const std::string& path, const Nrrd& n,
                                      const VolumeLimits& limits) {
  VolumeHeader h;
  h.format = VolumeFormat::kNrrd;
  HANDKIN_ASSIGN_OR_RETURN(h.scalar_type, ScalarTypeOfNrrd(n.type));

  // A 4-D .seg.nrrd carries its layers on a leading non-spatial axis.
  unsigned first_space_axis = 0;
  if (n.dim == 4 && !nrrdSpaceVecExists(n.spaceDim, n.axis[0].spaceDirection) &&
      nrrdSpaceVecExists(n.spaceDim, n.axis[1].spaceDirection)) {
    first_space_axis = 1;
    h.layers = static_cast<int64_t>(n.axis[0].size);
    if (h.layers > 64) {
      return InvalidArgumentError(
          "volume-not-3d",
          fmt::format("{} is 4-D with {} values along its first axis; only a Slicer "
                      "segmentation's layer axis (a few layers) is allowed",
                      path, h.layers));
    }
  } else if (n.dim != 3) {
    return InvalidArgumentError(
        "volume-not-3d", fmt::format("{} has {} dimensions; a volume must have 3", path, n.dim));
  }
  for (int a = 0; a < 3; ++a)
    h.grid.dims[a] = static_cast<int64_t>(n.axis[first_space_axis + a].size);
  HANDKIN_RETURN_IF_ERROR(CheckDimensions(h.grid.dims, limits).WithContext(path));
  HANDKIN_RETURN_IF_ERROR(
      CheckMemory(h.grid.VoxelCount(), h.layers, static_cast<int64_t>(nrrdTypeSize[n.type]), limits)
          .WithContext(path));

  if (n.spaceDim != 3) {
    return InvalidArgumentError(
        "volume-orientation-missing",
        fmt::format("{} has no 3-D space directions and origin, so the voxels have no position "
                    "in the scanner frame (teem: space dimension {})",
                    path, n.spaceDim));
  }
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d flips, ToRasFlips(n.space));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int a = 0; a < 3; ++a) {
    const double* dir = n.axis[first_space_axis + a].spaceDirection;
    if (!nrrdSpaceVecExists(3, dir)) {
      return InvalidArgumentError(
          "volume-orientation-missing",
          fmt::format("{}: axis {} has no space direction", path, first_space_axis + a));
    }
    for (int r = 0; r < 3; ++r) m(r, a) = dir[r];
  }
  for (int r = 0; r < 3; ++r) {
    m(r, 3) = std::isfinite(n.spaceOrigin[r]) ? n.spaceOrigin[r] : 0.0;
  }
  for (int r = 0; r < 3; ++r) {
    auto scale = UnitToMillimetres(n.spaceUnits[r]);
    if (!scale.ok()) return scale.status().WithContext(path);
    m.row(r).head<4>() *= *scale * flips[r];
  }
  // Direction lengths are the spacings: check them before the transform as a whole.
  for (int a = 0; a < 3; ++a) {
    const double len = m.col(a).head<3>().norm();
    if (!std::isfinite(len) || len == 0.0) {
      return InvalidArgumentError(
          "volume-spacing-invalid",
          fmt::format("{}: the space direction of axis {} has length {}; voxel spacing must be "
                      "finite and non-zero",
                      path, first_space_axis + a, len));
    }
  }
  h.grid.index_to_scanner = m;
  HANDKIN_RETURN_IF_ERROR(CheckTransform(m).WithContext(path));
  h.orientation_source = fmt::format("space directions ({})", SpaceName(n.space));
  HANDKIN_ASSIGN_OR_RETURN(h.segments, SlicerSegments(path, n, h.layers));
  return h;
}

StatusOr<NrrdPtr> LoadLocked(const std::string& path, bool header_only) {
  NrrdPtr n(nrrdNew());
  NrrdIoState* nio = nrrdIoStateNew();
  nrrdIoStateSet(nio, nrrdIoStateSkipData, header_only ? AIR_TRUE : AIR_FALSE);
  const int failed = nrrdLoad(n.get(), path.c_str(), nio);
  nrrdIoStateNix(nio);
  if (failed) {
    const std::string err = TakeTeemError();
    if (!header_only) {
      return InvalidArgumentError(
          "volume-truncated",
          fmt::format("{}: the voxel data could not be read in full; the file is truncated or "
                      "corrupt ({})",
                      path, err));
    }
    return InvalidArgumentError("volume-header-invalid",
                                fmt::format("{}: bad NRRD header ({})", path, err));
  }
  return n;
}

int EncodingType(const NrrdEncoding* e) {
  if (e == nrrdEncodingRaw) return nrrdEncodingTypeRaw;
  if (e == nrrdEncodingAscii) return nrrdEncodingTypeAscii;
  if (e == nrrdEncodingHex) return nrrdEncodingTypeHex;
  if (e == nrrdEncodingGzip) return nrrdEncodingTypeGzip;
  if (e == nrrdEncodingBzip2) return nrrdEncodingTypeBzip2;
  if (e == nrrdEncodingZRL) return nrrdEncodingTypeZRL;
  return nrrdEncodingTypeUnknown;
}

bool IsUnboundedEncoding(const NrrdEncoding* e) {
  return EncodingType(e) == nrrdEncodingTypeBzip2 || EncodingType(e) == nrrdEncodingTypeZRL;
}

// The header's text parsed by teem from memory (caller holds the mutex). The text was
// scanned first: it names no data file, so teem opens nothing.
StatusOr<NrrdHead> ParseHeaderTextLocked(const std::string& path, const std::string& text,
                                         const VolumeLimits& limits) {
  NrrdPtr n(nrrdNew());
  NrrdIoState* nio = nrrdIoStateNew();
  nrrdIoStateSet(nio, nrrdIoStateSkipData, AIR_TRUE);
  const int failed = nrrdStringRead(n.get(), text.c_str(), nio);
  const NrrdEncoding* encoding = nio->encoding;
  const unsigned data_files = nio->dataFNArr ? nio->dataFNArr->len : 0;
  const long byte_skip = nio->byteSkip;
  const unsigned line_skip = nio->lineSkip;
  nrrdIoStateNix(nio);
  if (failed) {
    return InvalidArgumentError("volume-header-invalid",
                                fmt::format("{}: bad NRRD header ({})", path, TakeTeemError()));
  }
  if (data_files > 0) {  // the scan should have caught it; never read further
    return InvalidArgumentError("volume-detached-data",
                                fmt::format("{} names a separate data file", path));
  }
  // Skips are for detached data (a raw file with a header of its own); in an attached one a
  // "byte skip: -1" makes teem decompress the whole stream unbounded.
  if ((byte_skip != 0 || line_skip != 0) && !limits.allow_detached_data) {
    return InvalidArgumentError(
        "volume-header-invalid",
        fmt::format("{}: 'byte skip' and 'line skip' are for detached data files", path));
  }
  if (IsUnboundedEncoding(encoding) && !limits.allow_unbounded_encodings) {
    return InvalidArgumentError(
        "volume-encoding-unsupported",
        fmt::format("{}: NRRD encoding '{}' is not accepted here (its decoded size is not bounded "
                    "by the file's); use raw or gzip",
                    path, encoding->name));
  }
  NrrdHead head;
  HANDKIN_ASSIGN_OR_RETURN(head.header, HeaderFromNrrd(path, *n, limits));
  head.encoding = EncodingType(encoding);
  head.value_bytes = head.header.grid.VoxelCount() * head.header.layers *
                     static_cast<int64_t>(nrrdTypeSize[n->type]);
  head.values = head.header.grid.VoxelCount() * head.header.layers;
  return head;
}

}  // namespace

StatusOr<NrrdHeaderText> ScanNrrdHeader(std::string_view bytes, bool complete) {
  NrrdHeaderText out;
  size_t pos = 0, lines = 0;
  bool seen_dimension = false, seen_space = false;
  // The first line teem would stumble on; reported unless the header names a data file
  // (then that is the reason: a LIST's file names are no fields either).
  std::optional<Status> problem;
  const auto note = [&](Status s) {
    if (!problem) problem = std::move(s);
  };
  while (true) {
    if (pos >= bytes.size()) {
      if (!complete) {
        return InvalidArgumentError(
            "volume-header-invalid",
            fmt::format("the NRRD header does not end (no empty line) within {} bytes",
                        bytes.size()));
      }
      out.length = bytes.size();
      break;
    }
    size_t eol = bytes.find('\n', pos);
    const bool last = eol == std::string_view::npos;
    if (last) eol = bytes.size();
    std::string_view line = bytes.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = last ? eol : eol + 1;
    if (line.empty()) {
      out.length = pos;
      break;
    }
    // teem parses key/value lines in quadratic time: a header of many is an attack.
    if (++lines > kMaxNrrdHeaderLines) {
      return InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("the NRRD header has more than {} lines", kMaxNrrdHeaderLines));
    }
    // What teem and this scan call a line must be the same: no NUL (a C string ends there),
    // no carriage return but before a newline (teem ends lines there too), no other
    // control character.
    for (const char c : line) {
      const auto u = static_cast<unsigned char>(c);
      if (u < 0x20 && c != '\t') {
        return InvalidArgumentError(
            "volume-header-invalid",
            fmt::format("the NRRD header holds control character 0x{:02x} in line {}", u, lines));
      }
    }
    // teem knows a field by the text before ": " (any case; "data file" or "datafile"), and a
    // comment by a '#' first. The test here is looser on purpose, comments included: whatever
    // stands before the first ':' once blanks and '#' are gone and letters lowered.
    std::string field;
    for (char c : line.substr(0, line.find(':'))) {
      if (c != ' ' && c != '\t' && c != '#')
        field += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    if (field == "datafile") out.detached = true;
    if (lines == 1) continue;  // the magic, checked by the caller
    // The format wants the dimension before per-axis fields and the space before the space
    // fields; teem refuses a header out of order but leaks on the way (found by the fuzzer),
    // so such a header is refused here, before teem sees it.
    if (line.front() == '#') continue;
    // As teem tells them: a field when the text before the first ": " names one, else a
    // key/value when it holds ":=" (a ":=" later in a field line does not make it one).
    const size_t colon = line.find(": ");
    const bool is_field =
        colon != std::string_view::npos &&
        airEnumVal(nrrdField, std::string(line.substr(0, colon)).c_str()) != nrrdField_unknown;
    if (!is_field) {
      // teem copies a line it cannot use into its error message through a fixed stack buffer
      // (about 1 kB: the fuzzer smashed it), so such a line is refused here, and key/values,
      // which teem stores, are bounded below that.
      if (line.find(":=") == std::string_view::npos) {
        note(InvalidArgumentError(
            "volume-header-invalid",
            fmt::format("NRRD header line {} is neither a field nor a key:=value", lines)));
      } else if (line.size() > kMaxNrrdKeyValueLine) {
        note(InvalidArgumentError(
            "volume-header-invalid",
            fmt::format("NRRD key/value line {} is {} bytes long; at most {} are accepted", lines,
                        line.size(), kMaxNrrdKeyValueLine)));
      }
      continue;
    }
    // teem reads some field values (kinds, units, centers) into fixed buffers without a
    // bound: a field line of a few kB smashed its stack (found by the fuzzer). Real fields
    // (space directions at full precision included) are far shorter.
    if (line.size() > kMaxNrrdFieldLine) {
      note(InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("NRRD field line {} is {} bytes long; at most {} are accepted", lines,
                      line.size(), kMaxNrrdFieldLine)));
    }
    static const std::set<std::string, std::less<>> kPerAxis = {
        "sizes",      "spacings", "thicknesses", "axismins", "axismaxs",       "centers",
        "centerings", "labels",   "units",       "kinds",    "spacedirections"};
    static const std::set<std::string, std::less<>> kOfSpace = {"spacedirections", "spaceorigin",
                                                                "spaceunits", "measurementframe"};
    if (field == "dimension") seen_dimension = true;
    if (field == "space" || field == "spacedimension") seen_space = true;
    if ((kPerAxis.count(field) && !seen_dimension) || (kOfSpace.count(field) && !seen_space)) {
      note(InvalidArgumentError(
          "volume-header-invalid",
          fmt::format("NRRD field '{}' comes before the {} it depends on", field,
                      kOfSpace.count(field) && !seen_space ? "space" : "dimension")));
    }
  }
  if (problem && !out.detached) return *problem;
  out.text = std::string(bytes.substr(0, out.length));
  return out;
}

StatusOr<NrrdHead> ParseNrrdHeader(const std::string& path, const NrrdHeaderText& text,
                                   const VolumeLimits& limits) {
  if (text.detached) {
    return InvalidArgumentError(
        "volume-detached-data",
        fmt::format("{} is an NRRD header that names a separate data file; send a single "
                    ".nrrd file with its data attached",
                    path));
  }
  std::lock_guard lock(TeemMutex());
  return ParseHeaderTextLocked(path, text.text, limits);
}

Status CheckNrrdDataFits(const std::string& path, const NrrdHead& head, int64_t available) {
  // The fewest bytes that can hold the data in each encoding: raw as is, hex two characters
  // a byte, ascii at least one character a value, gzip at most 1032 bytes from one.
  int64_t needed = head.value_bytes;
  switch (head.encoding) {
    case nrrdEncodingTypeHex: needed = 2 * head.value_bytes; break;
    case nrrdEncodingTypeAscii: needed = head.values; break;
    case nrrdEncodingTypeGzip: needed = (head.value_bytes + 1031) / 1032; break;
    case nrrdEncodingTypeRaw: break;
    default: return Status::Ok();  // bzip2, zrl: allowed only where unbounded input is
  }
  if (available < needed) {
    return InvalidArgumentError(
        "volume-truncated",
        fmt::format("{} holds {} bytes of voxel data; its header promises {} values ({} bytes), "
                    "which cannot fit",
                    path, available, head.values, head.value_bytes));
  }
  return Status::Ok();
}

StatusOr<VolumeHeader> ReadNrrdHeader(const std::string& path, const VolumeLimits& limits) {
  std::lock_guard lock(TeemMutex());
  HANDKIN_ASSIGN_OR_RETURN(NrrdPtr n, LoadLocked(path, /*header_only=*/true));
  return HeaderFromNrrd(path, *n, limits);
}

StatusOr<RawVolume> LoadNrrd(const std::string& path, const VolumeLimits& limits) {
  std::lock_guard lock(TeemMutex());
  HANDKIN_ASSIGN_OR_RETURN(NrrdPtr n, LoadLocked(path, /*header_only=*/false));
  RawVolume raw;
  HANDKIN_ASSIGN_OR_RETURN(raw.header, HeaderFromNrrd(path, *n, limits));
  raw.data = n->data;
  raw.owner = std::shared_ptr<Nrrd>(n.release(), NrrdNuker());
  return raw;
}

}  // namespace handkin::volume_internal
