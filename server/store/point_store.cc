#include "server/store/point_store.h"

#include <fmt/format.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/files.h"
#include "server/store/job_store.h"

namespace handkin {
namespace {

constexpr char kMagic[8] = {'H', 'K', 'P', 'T', 'S', '0', '0', '1'};

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool Get(std::istream& in, T& v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(&v), sizeof(T)));
}

void PutVectors(std::ostream& out, const std::vector<Eigen::Vector3d>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(Eigen::Vector3d)));
}
bool GetVectors(std::istream& in, std::vector<Eigen::Vector3d>& v, uint64_t n) {
  v.resize(n);
  return static_cast<bool>(in.read(reinterpret_cast<char*>(v.data()),
                                   static_cast<std::streamsize>(n * sizeof(Eigen::Vector3d))));
}

}  // namespace

std::string PointSetPath(const std::string& data_dir, const std::string& labels_sha256,
                         const std::string& image_sha256) {
  return fmt::format("{}/points/{}-{}.pts", data_dir, labels_sha256,
                     image_sha256.empty() ? "mask" : image_sha256);
}

Status WritePointSets(const std::string& path, const std::vector<BonePoints>& bones) {
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  std::ostringstream out(std::ios::binary);
  out.write(kMagic, sizeof kMagic);
  Put(out, static_cast<uint64_t>(bones.size()));
  for (const BonePoints& b : bones) {
    Put(out, static_cast<int32_t>(Index(b.bone)));
    Put(out, static_cast<uint64_t>(b.points.size()));
    Put(out, b.mask_voxels);
    Put(out, b.quantile_percent);
    Put(out, b.centroid);
    PutVectors(out, b.points);
    PutVectors(out, b.normals);
  }
  if (Status s = WriteFileAtomically(path, out.view()); !s.ok())
    return UnavailableError("points-write-failed", s.message());
  return Status::Ok();
}

StatusOr<std::vector<BonePoints>> ReadPointSets(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("points-missing", fmt::format("no point sets {}", path));
  const Status corrupt = DataLossError("points-corrupt", fmt::format("{} is damaged", path));
  char magic[sizeof kMagic];
  uint64_t count = 0;
  if (!in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof kMagic) != 0 ||
      !Get(in, count) || count > kBoneCount) {
    return corrupt;
  }
  std::vector<BonePoints> bones(count);
  for (BonePoints& b : bones) {
    int32_t bone = 0;
    uint64_t n = 0;
    if (!Get(in, bone) || bone < 0 || bone >= kBoneCount || !Get(in, n) || n > (1u << 26) ||
        !Get(in, b.mask_voxels) || !Get(in, b.quantile_percent) || !Get(in, b.centroid) ||
        !GetVectors(in, b.points, n) || !GetVectors(in, b.normals, n)) {
      return corrupt;
    }
    b.bone = static_cast<Bone>(bone);
  }
  return bones;
}

}  // namespace handkin
