#include "server/service/jobs/image_postures.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "core/io/json_parse.h"
#include "core/io/pose_json.h"
#include "core/registration/image_registration.h"
#include "core/registration/label_propagation.h"
#include "core/registration/pose_record.h"
#include "core/util/clock.h"
#include "core/util/ids.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/jobs/posture_points.h"
#include "server/store/file_store.h"
#include "server/store/hand_store.h"
#include "server/store/pose_store.h"
#include "server/store/posture_store.h"

namespace handkin {
namespace {

// The job's progress seen through one batch: the batch's units placed among all of the
// postures' (each posture counts a search and its passes), cancellation passed through.
class BatchProgress : public Progress {
 public:
  BatchProgress(JobProgress& job, int64_t base, int64_t total)
      : job_(job), base_(base), total_(total) {}
  void Update(int64_t done, int64_t /*total*/, std::string_view message) override {
    job_.Update(base_ + done, total_, message);
  }
  bool IsCancelled() const override { return job_.IsCancelled(); }

 private:
  JobProgress& job_;
  int64_t base_, total_;
};

// The propagated label map written where the file store takes it from (synced), removed when
// this goes unless the store took it (Keep renames it away).
struct WrittenFile {
  std::string path, sha256;
  int64_t size = 0;
  WrittenFile() = default;
  WrittenFile(const WrittenFile&) = delete;
  WrittenFile& operator=(const WrittenFile&) = delete;
  ~WrittenFile() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove(path, ec);
  }
};

Status WritePropagated(const SqliteBackend& backend, const LabelVolume& labels,
                       const LabelMapping& mapping, WrittenFile* out) {
  // A name of its own: a job whose lease was lost may run twice at once.
  out->path = fmt::format("{}/propagated-{}.nii.gz", backend.TempDir(), NewId());
  HANDKIN_RETURN_IF_ERROR(WriteLabelVolumeNifti(out->path, labels, mapping));
  HANDKIN_RETURN_IF_ERROR(FileStore::Sync(out->path));
  out->sha256 = FileStore::HashOf(out->path);
  std::error_code ec;
  out->size = static_cast<int64_t>(std::filesystem::file_size(out->path, ec));
  if (ec) return InternalError("cannot read the propagated label map's size");
  return Status::Ok();
}

// The label values the propagated maps are written with: those an upload without labels=
// is read with (the hand's label table or mapping, else the default), so that a corrected map
// goes back as it came; the reference's own when those do not name every bone it has.
StatusOr<LabelMapping> PropagatedMapping(Database& db, const std::string& hand,
                                         const LabelVolume& reference) {
  HANDKIN_ASSIGN_OR_RETURN(const Hand h, HandStore(db).Visible(hand, Viewer{"", true}));
  LabelMapping uploads = LabelMapping::Default();
  if (h.label_spec) {
    HANDKIN_ASSIGN_OR_RETURN(const LabelSpec spec, LabelSpec::Parse(*h.label_spec));
    if (spec.mapping) uploads = *spec.mapping;
  }
  for (const BoneInfo& b : AllBones()) {
    if (reference.voxel_counts[Index(b.bone)] > 0 && !uploads.LabelOf(b.bone))
      return reference.mapping;
  }
  return uploads;
}

// A posture's image that cannot be read: the server's path is no business of the client's;
// the posture is.
Status Unreadable(const Status& why, const PostureFiles& posture) {
  return Status(why.code(), why.reason(),
                fmt::format("the image of {} cannot be read", posture.name));
}

// Each posture's image as float, in bytes, from its header.
StatusOr<std::vector<int64_t>> ImageBytes(const std::vector<const PostureFiles*>& todo,
                                          const VolumeLimits& limits) {
  std::vector<int64_t> bytes;
  for (const PostureFiles* p : todo) {
    StatusOr<VolumeHeader> header = ReadVolumeHeader(p->image, limits);
    if (!header.ok()) return Unreadable(header.status(), *p);
    bytes.push_back(header->grid.VoxelCount() * static_cast<int64_t>(sizeof(float)));
  }
  return bytes;
}

// One posture's stored poses: the motions to draw, and the documents together (what a later
// check compares, to see that nobody reviewed them meanwhile).
struct StoredPoses {
  BoneMotions motions;
  std::string documents;
};

StatusOr<StoredPoses> StoredPosesOf(Database& db, const std::string& hand,
                                    const std::string& posture) {
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PoseRow> rows,
                           PoseStore(db).ListInPosture(hand, posture));
  StoredPoses out;
  for (const PoseRow& row : rows) {
    out.documents += row.bone + "\n" + row.document + "\n";
    HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json document, ParseJson(row.document));
    HANDKIN_ASSIGN_OR_RETURN(const PoseRecord pose, PoseRecordFromJson(document));
    // As the first draw (image_registration's GuideOf): every bone with its motion, but for
    // those a person discarded.
    if (pose.status == PoseStatus::kDiscarded && pose.HasFlag("discarded-by-review")) continue;
    out.motions[Index(pose.bone)] = pose.motion;
  }
  return out;
}

}  // namespace

std::vector<std::pair<size_t, size_t>> ImageBatches(const std::vector<int64_t>& bytes,
                                                    int64_t max_count, int64_t max_bytes) {
  std::vector<std::pair<size_t, size_t>> batches;
  size_t first = 0;
  while (first < bytes.size()) {
    size_t last = first + 1;
    int64_t held = bytes[first];
    while (last < bytes.size() && static_cast<int64_t>(last - first) < max_count &&
           held + bytes[last] <= max_bytes) {
      held += bytes[last];
      ++last;
    }
    batches.emplace_back(first, last);
    first = last;
  }
  return batches;
}

int64_t ImagePostureWorkUnits(int64_t postures, const RegistrationOptions& options) {
  return postures * (1 + ImageRegistrationOptions::From(options).passes);
}

StatusOr<RegistrationCounts> RegisterImagePostures(JobContext& c, const PostureFiles& reference,
                                                   const std::vector<const PostureFiles*>& todo,
                                                   const RegistrationOptions& registration,
                                                   const StorePosturePoses& store) {
  RegistrationCounts counts;
  if (todo.empty()) return counts;
  const ImageRegistrationOptions options = ImageRegistrationOptions::From(registration);
  const VolumeLimits limits = c.backend.UploadLimits();
  // The batches, sized from the images' headers before any work.
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<int64_t> bytes, ImageBytes(todo, limits));
  c.progress.Report(0, 1, "preparing the reference's templates");
  HANDKIN_ASSIGN_OR_RETURN(const LabelReadOptions read, LabelReadOptionsOf(reference, limits));
  HANDKIN_ASSIGN_OR_RETURN(LabelVolume labels, ReadLabelVolume(reference.labels, read));
  HANDKIN_ASSIGN_OR_RETURN(const GreyVolume ref_image, ReadGreyVolume(reference.image, limits));
  HANDKIN_ASSIGN_OR_RETURN(const ImageReference prepared,
                           PrepareImageReference(std::move(labels), ref_image, options, c.pool));

  HANDKIN_ASSIGN_OR_RETURN(const LabelMapping mapping,
                           PropagatedMapping(c.db, *c.job.hand_id, prepared.labels));

  // Postures in batches as wide as the pool (each posture's search is one thread's work) and
  // within kImageBatchBytes; stored as each batch ends: an interrupted job keeps what it
  // finished.
  const int64_t n = static_cast<int64_t>(todo.size());
  const int64_t units = ImagePostureWorkUnits(n, registration);
  for (const auto& [first_index, last_index] :
       ImageBatches(bytes, std::max(1, c.pool.concurrency()), kImageBatchBytes)) {
    const auto first = static_cast<int64_t>(first_index), last = static_cast<int64_t>(last_index);
    if (c.progress.IsCancelled()) return CancelledError("registration stopped");
    std::vector<GreyVolume> images;
    images.reserve(static_cast<size_t>(last - first));
    std::vector<ImagePosture> postures;
    for (int64_t i = first; i < last; ++i) {
      StatusOr<GreyVolume> image = ReadGreyVolume(todo[i]->image, limits);
      if (!image.ok()) return Unreadable(image.status(), *todo[i]);
      images.push_back(std::move(*image));
    }
    for (int64_t i = first; i < last; ++i) postures.push_back({todo[i]->name, &images[i - first]});
    BatchProgress progress(c.progress, first * (1 + options.passes), units);
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<ImagePostureResult> results,
                             RegisterIntoImages(prepared, postures, options, c.pool, progress));
    for (int64_t i = first; i < last; ++i) {
      const PostureFiles& posture = *todo[i];
      const ImagePostureResult& r = results[i - first];
      WrittenFile file;
      HANDKIN_RETURN_IF_ERROR(WritePropagated(c.backend, r.propagated, mapping, &file));
      std::vector<PoseRow> rows;
      for (const BonePoseEstimate& e : r.poses)
        rows.push_back({posture.name, std::string(NameOf(e.bone)), DumpJson(PoseEstimateJson(e))});
      // The file's rename and its row under the files lock, as for an upload.
      const auto keep = [&]() -> Status {
        HANDKIN_RETURN_IF_ERROR(
            c.backend.Files(c.db).Keep(file.path, file.sha256, file.size, WallClock()));
        return PostureStore(c.db).SetPropagated(*c.job.hand_id, posture.name, file.sha256,
                                                WallClock());
      };
      StatusOr<bool> stored = [&] {
        const std::unique_lock files_lock = c.backend.LockFiles();
        return store(posture, rows, keep);
      }();
      HANDKIN_RETURN_IF_ERROR(stored.status());
      if (*stored) {
        ++counts.postures;
        counts.poses += static_cast<int64_t>(rows.size());
      } else {
        ++counts.stale;
      }
    }
  }
  return counts;
}

namespace {

// What became of one posture's redrawn map.
enum class Redrawn { kStored, kPosesChanged, kPostureChanged };

// One posture's map drawn from its stored poses and stored, unless the posture, the reference
// or the poses changed meanwhile.
StatusOr<Redrawn> RedrawOne(JobContext& c, const PostureFiles& posture, const LabelVolume& labels,
                            const LabelMapping& mapping, const VolumeLimits& limits,
                            const StorePosturePoses& store) {
  HANDKIN_ASSIGN_OR_RETURN(const VolumeHeader header, ReadVolumeHeader(posture.image, limits));
  HANDKIN_ASSIGN_OR_RETURN(const StoredPoses poses,
                           StoredPosesOf(c.db, *c.job.hand_id, posture.name));
  // Every bone discarded by a person: a map of background, which says so.
  WrittenFile file;
  HANDKIN_RETURN_IF_ERROR(WritePropagated(
      c.backend, PropagateLabels(labels, poses.motions, header.grid, c.pool), mapping, &file));
  bool kept = false;
  const auto keep = [&]() -> Status {
    HANDKIN_ASSIGN_OR_RETURN(const StoredPoses now,
                             StoredPosesOf(c.db, *c.job.hand_id, posture.name));
    if (now.documents != poses.documents) return Status::Ok();  // reviewed meanwhile
    HANDKIN_RETURN_IF_ERROR(
        c.backend.Files(c.db).Keep(file.path, file.sha256, file.size, WallClock()));
    kept = true;
    return PostureStore(c.db).SetPropagated(*c.job.hand_id, posture.name, file.sha256, WallClock());
  };
  const std::unique_lock files_lock = c.backend.LockFiles();
  HANDKIN_ASSIGN_OR_RETURN(const bool stored, store(posture, {}, keep));
  if (!stored) return Redrawn::kPostureChanged;
  return kept ? Redrawn::kStored : Redrawn::kPosesChanged;
}

}  // namespace

StatusOr<int64_t> RedrawPropagated(JobContext& c, const PostureFiles& reference,
                                   const std::vector<const PostureFiles*>& postures,
                                   const StorePosturePoses& store) {
  if (postures.empty()) return int64_t{0};
  const VolumeLimits limits = c.backend.UploadLimits();
  HANDKIN_ASSIGN_OR_RETURN(const LabelReadOptions read, LabelReadOptionsOf(reference, limits));
  HANDKIN_ASSIGN_OR_RETURN(const LabelVolume labels, ReadLabelVolume(reference.labels, read));
  HANDKIN_ASSIGN_OR_RETURN(const LabelMapping mapping,
                           PropagatedMapping(c.db, *c.job.hand_id, labels));
  int64_t drawn = 0;
  for (const PostureFiles* posture : postures) {
    if (c.progress.IsCancelled()) return CancelledError("registration stopped");
    // Reviewed again while it was drawn: drawn again from those poses (a few times at most).
    // Uploaded again (or the reference): nothing to draw; the registration it queued does.
    constexpr int kAttempts = 3;
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
      const StatusOr<Redrawn> result = RedrawOne(c, *posture, labels, mapping, limits, store);
      // One posture's trouble (a pose document or an image header that no longer reads) is
      // not the other postures': it keeps no map, and the next registration tries again.
      if (!result.ok() || *result == Redrawn::kPostureChanged) break;
      if (*result == Redrawn::kStored) {
        ++drawn;
        break;
      }
    }
  }
  return drawn;
}

}  // namespace handkin
