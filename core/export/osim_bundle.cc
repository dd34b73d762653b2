#include "core/export/osim_bundle.h"

#include <fmt/format.h>
#include <zip.h>

#include <filesystem>
#include <list>
#include <nlohmann/json.hpp>
#include <utility>

#include "core/export/hand_figure.h"
#include "core/export/osim_model.h"
#include "core/export/vtp_writer.h"
#include "core/io/model_json.h"

namespace handkin {
namespace {

// libzip reads the entries' bytes at zip_close, so they live here until then.
class ZipWriter {
 public:
  static StatusOr<ZipWriter> Open(const std::string& path) {
    int error = 0;
    zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
    if (!z) {
      zip_error_t e;
      zip_error_init_with_code(&e, error);
      const std::string why = zip_error_strerror(&e);
      zip_error_fini(&e);
      return InternalError(fmt::format("cannot create {}: {}", path, why));
    }
    return ZipWriter(z);
  }
  ZipWriter(ZipWriter&& o) noexcept
      : zip_(std::exchange(o.zip_, nullptr)), data_(std::move(o.data_)) {}
  ZipWriter(const ZipWriter&) = delete;
  ~ZipWriter() {
    if (zip_) zip_discard(zip_);
  }

  Status Add(const std::string& name, std::string bytes) {
    const std::string& kept = data_.emplace_back(std::move(bytes));
    zip_source_t* src = zip_source_buffer(zip_, kept.data(), kept.size(), 0);
    if (!src || zip_file_add(zip_, name.c_str(), src, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE) < 0) {
      if (src) zip_source_free(src);
      return InternalError(fmt::format("{}: {}", name, zip_strerror(zip_)));
    }
    return Status::Ok();
  }

  Status AddDirectory(const std::string& name) {
    if (zip_dir_add(zip_, name.c_str(), ZIP_FL_ENC_UTF_8) < 0)
      return InternalError(fmt::format("{}: {}", name, zip_strerror(zip_)));
    return Status::Ok();
  }

  Status Close() {
    zip_t* z = std::exchange(zip_, nullptr);
    if (zip_close(z) < 0) {
      const std::string why = zip_strerror(z);
      zip_discard(z);
      return InternalError(why);
    }
    return Status::Ok();
  }

 private:
  explicit ZipWriter(zip_t* z) : zip_(z) {}
  zip_t* zip_;
  std::list<std::string> data_;  // stable addresses
};

TriangleMesh InBodyFrame(TriangleMesh mesh, const RigidTransform& body) {
  const RigidTransform to_body = body.Inverse();
  mesh.Transform(to_body.rotation, to_body.translation);
  mesh.Scale(1e-3);
  return mesh;
}

}  // namespace

bool OsimBundleOptions::IsValid(std::string* why) const {
  if (name.empty() || name.size() > 64 ||
      name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") !=
          std::string::npos) {
    *why = "name must be 1-64 letters, digits, '_' or '-'";
    return false;
  }
  if (!(density_kg_per_mm3 > 0)) {
    *why = "density must be positive";
    return false;
  }
  return mesh.IsValid(why);
}

StatusOr<OsimBundleSummary> WriteOsimBundle(const ModelKinematics& kinematics,
                                            const LabelVolume& reference_labels,
                                            const std::string& zip_path,
                                            const OsimBundleOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("export-options-invalid", why);
  HANDKIN_RETURN_IF_ERROR(CheckExportable(kinematics));  // before a second of meshing
  const auto report = [&](int done, int total, std::string_view message) {
    if (options.progress) options.progress(done, total, message);
  };
  report(0, 3, "mass properties");
  const auto mass = BoneMassProperties(reference_labels, options.density_kg_per_mm3);
  report(1, 3, "bone meshes");
  const auto meshes = BoneSurfaceMeshes(reference_labels, options.mesh);
  report(2, 3, "model and zip");

  OsimModelOptions osim{.name = options.name, .credits = options.credits, .bodies = {}};
  OsimBundleSummary summary;
  HANDKIN_ASSIGN_OR_RETURN(ZipWriter zip, ZipWriter::Open(zip_path));
  const std::string folder = options.name + "/";
  HANDKIN_RETURN_IF_ERROR(zip.AddDirectory(folder));
  HANDKIN_RETURN_IF_ERROR(zip.AddDirectory(folder + "Geometry/"));
  for (const BoneInfo& b : AllBones()) {
    const int i = Index(b.bone);
    osim.bodies[i].mass = mass[i];
    if (!meshes[i] || !kinematics.has_centroid[i]) continue;
    const TriangleMesh local = InBodyFrame(*meshes[i], OsimBodyFrame(kinematics, b.bone));
    osim.bodies[i].mesh_file = fmt::format("{}.vtp", b.name);
    HANDKIN_RETURN_IF_ERROR(
        zip.Add(folder + "Geometry/" + osim.bodies[i].mesh_file, VtpPolyData(local)));
    ++summary.meshes;
    summary.triangles += static_cast<int64_t>(local.triangles.size());
  }
  HANDKIN_ASSIGN_OR_RETURN(std::string xml, OsimModelXml(kinematics, osim));
  HANDKIN_RETURN_IF_ERROR(zip.Add(folder + options.name + ".osim", std::move(xml)));
  // The picture needs a bone: a label map without any gives a bundle without it.
  StatusOr<std::string> preview = HandFigureSvg(reference_labels, kinematics);
  if (preview.ok())
    HANDKIN_RETURN_IF_ERROR(zip.Add(folder + "preview.svg", std::move(*preview)));
  else if (preview.status().reason() != "figure-no-bones")
    return preview.status();
  HANDKIN_RETURN_IF_ERROR(zip.Close());
  for (bool c : kinematics.has_centroid) summary.bodies += c ? 1 : 0;
  summary.zip_bytes = static_cast<int64_t>(std::filesystem::file_size(zip_path));
  report(3, 3, "done");
  return summary;
}

}  // namespace handkin
