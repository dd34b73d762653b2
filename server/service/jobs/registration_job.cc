// Registration (eqs. 1-6): every posture's bones against the reference posture's; one pose
// row per (posture, bone), replaced when the job runs again. What to register and how the
// results are stored is decided here; the postures are registered by the server's executor
// (server/service/executor/: this process's threads, or Slurm array tasks).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <set>

#include "api/requests.h"
#include "core/io/json_parse.h"
#include "core/registration/review_summary.h"
#include "core/util/clock.h"
#include "server/service/executor/registration_executor.h"
#include "server/service/jobs/image_postures.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/jobs/posture_points.h"
#include "server/store/pose_store.h"
#include "server/store/posture_store.h"

namespace handkin {
namespace {

// Stores one posture's poses in one transaction, unless the posture (or the reference) was
// uploaded again while it was registered: then these poses describe files that are gone, the
// upload dropped the old ones, and the next registration computes them from what is stored.
StatusOr<bool> StorePoses(JobContext& c, const PostureFiles& reference, const PostureFiles& posture,
                          const std::vector<PoseRow>& poses, const std::function<Status()>& also) {
  WriteTransaction tx(c.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_ASSIGN_OR_RETURN(const bool posture_current, posture.StillStored(c.db, *c.job.hand_id));
  HANDKIN_ASSIGN_OR_RETURN(const bool reference_current,
                           reference.StillStored(c.db, *c.job.hand_id));
  if (!posture_current || !reference_current) return false;
  PoseStore store(c.db);
  for (const PoseRow& row : poses)
    HANDKIN_RETURN_IF_ERROR(store.Put(*c.job.hand_id, row, c.job.id, WallClock()));
  if (also) HANDKIN_RETURN_IF_ERROR(also());
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return true;
}

}  // namespace

namespace {

// The postures still without poses, in two lists: those with label maps (for the executor) and
// those with an image alone (registered into it here). Pointers into `postures` / `images`.
struct RegistrationRound {
  RegistrationPlan plan;
  std::vector<const PostureFiles*> from_images;
};

StatusOr<RegistrationRound> PlanRound(JobContext& c, const std::string& reference_name,
                                      const std::vector<PostureFiles>& postures,
                                      const std::vector<PostureFiles>& images) {
  RegistrationRound round;
  const auto missing = [&](const PostureFiles& p) -> StatusOr<bool> {
    HANDKIN_ASSIGN_OR_RETURN(const int64_t done,
                             PoseStore(c.db).CountInPosture(*c.job.hand_id, p.name));
    return done == 0;
  };
  for (const PostureFiles& p : postures) {
    round.plan.stored.push_back(&p);
    if (p.name == reference_name) {
      round.plan.reference = &p;
      continue;
    }
    HANDKIN_ASSIGN_OR_RETURN(const bool todo, missing(p));
    if (todo) round.plan.todo.push_back(&p);
  }
  for (const PostureFiles& p : images) {
    HANDKIN_ASSIGN_OR_RETURN(const bool todo, missing(p));
    if (todo) round.from_images.push_back(&p);
  }
  if (!round.plan.reference) {
    return FailedPreconditionError("reference-posture-missing",
                                   fmt::format("no label map for {}", reference_name));
  }
  return round;
}

// The propagated maps a person's review of a pose dropped (image-only postures with poses and
// no map), drawn again from the poses as they are now.
StatusOr<int64_t> RedrawReviewed(JobContext& c, const std::string& reference_name) {
  const std::string& hand = *c.job.hand_id;
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(c.backend, c.db, hand));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> images,
                           ImagePosturesOf(c.backend, c.db, hand));
  const auto reference = std::find_if(postures.begin(), postures.end(),
                                      [&](const auto& p) { return p.name == reference_name; });
  if (reference == postures.end()) return int64_t{0};
  // Only poses made against this reference are drawn with its labels.
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> references,
                           PoseStore(c.db).References(hand));
  if (references != std::vector<std::string>{reference_name}) return int64_t{0};
  // The rows ImagePosturesOf read its files from say which have poses and no map.
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> rows, PostureStore(c.db).ImageOnly(hand));
  std::vector<const PostureFiles*> redraw;
  for (const PostureFiles& p : images) {
    const auto row =
        std::find_if(rows.begin(), rows.end(), [&](const Posture& r) { return r.name == p.name; });
    if (row != rows.end() && row->registered_bones > 0 && !row->propagated) redraw.push_back(&p);
  }
  const StorePosturePoses store = [&](const PostureFiles& posture,
                                      const std::vector<PoseRow>& poses,
                                      const std::function<Status()>& also) {
    return StorePoses(c, *reference, posture, poses, also);
  };
  return RedrawPropagated(c, *reference, redraw, store);
}

// The hand's bones whose poses need review in most postures (review_summary.h), over every
// stored pose, as the job's result shows them; nullopt where the poses cannot be read. The
// poses are committed by then: a summary of them never fails the work that made them.
std::optional<nlohmann::json> FlaggedBones(JobContext& c) {
  std::vector<std::string> unreadable;
  auto records = PoseStore(c.db).ListRecords(*c.job.hand_id, unreadable);
  if (!records.ok()) {
    spdlog::warn("job {}: no flagged_bones, the poses were not read: {}", c.job.id,
                 records.status().ToString());
    return std::nullopt;
  }
  for (const std::string& why : unreadable)
    spdlog::warn("job {}: pose {} left out of flagged_bones", c.job.id, why);
  nlohmann::json out = nlohmann::json::array();
  for (const BoneFlagCount& b : BonesFlaggedInMostPostures(*records)) {
    out.push_back({{"bone", std::string(NameOf(b.bone))},
                   {"needs_review", b.needs_review},
                   {"postures", b.postures}});
  }
  return out;
}

}  // namespace

// Every posture without poses yet, against the reference posture (a posture whose poses an
// interrupted run wrote is done; its rows would be replaced by a run that redid it): postures
// with label maps by the executor, postures with an image alone into their images
// (image_postures.h). Postures uploaded while it ran (again, or new) are registered from what
// is stored then in another round, on this worker (up to three rounds). Result: {"postures": n
// stored, "poses": m, "from_images": postures registered into their images, "stale": postures
// uploaded again meanwhile and not stored, "redrawn": propagated maps drawn again after a
// person's review of a pose (RedrawReviewed), "flagged_bones": [{"bone", "needs_review",
// "postures"}] for bones whose poses need review in most postures (review_summary.h)}.
StatusOr<nlohmann::json> RunRegistrationJob(JobContext& c) {
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(c.job.params));
  // Checked again here: a job queued by an older server (or written by hand) is data too.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json checked, api::RegistrationParams(params));
  if (!params.contains("reference_posture") || !params["reference_posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "a registration names its reference");
  const std::string reference_name = params["reference_posture"].get<std::string>();
  RegistrationOptions options;
  options.repeats = static_cast<int>(checked.value("repeats", int64_t{options.repeats}));
  options.seed = static_cast<uint64_t>(checked.value("seed", static_cast<int64_t>(options.seed)));
  RegistrationCounts total;
  int64_t from_images = 0;
  // What earlier rounds took, by name and files: a posture is taken again only once it was
  // uploaded again (one that got no pose rows is not retried within the job).
  std::set<std::string> taken;
  const auto key = [](const PostureFiles& p) {
    return p.name + "/" + p.labels_sha256 + "/" + p.image_sha256;
  };
  std::unique_ptr<RegistrationExecutor> local;  // rounds after the first
  constexpr int kRounds = 3;
  for (int round_index = 0; round_index < kRounds; ++round_index) {
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                             PosturesOf(c.backend, c.db, *c.job.hand_id));
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> images,
                             ImagePosturesOf(c.backend, c.db, *c.job.hand_id));
    HANDKIN_ASSIGN_OR_RETURN(RegistrationRound round,
                             PlanRound(c, reference_name, postures, images));
    const auto seen = [&](const PostureFiles* p) { return taken.count(key(*p)) > 0; };
    std::erase_if(round.plan.todo, seen);
    std::erase_if(round.from_images, seen);
    if (round_index > 0 && round.plan.todo.empty() && round.from_images.empty()) break;
    for (const PostureFiles* p : round.plan.todo) taken.insert(key(*p));
    for (const PostureFiles* p : round.from_images) taken.insert(key(*p));
    round.plan.options = options;
    const PostureFiles& reference = *round.plan.reference;
    // Said before any work: postures without labels need the reference's image.
    if (!round.from_images.empty() && reference.image.empty()) {
      return FailedPreconditionError(
          "reference-image-missing",
          fmt::format("{} has no label map, and the reference {} no image to find its bones by",
                      round.from_images.front()->name, reference.name));
    }
    const StorePosturePoses store = [&](const PostureFiles& posture,
                                        const std::vector<PoseRow>& poses,
                                        const std::function<Status()>& also) {
      return StorePoses(c, reference, posture, poses, also);
    };
    // The server's executor takes the first round. A later round's few postures are
    // registered here: an executor's record of its work (Slurm's task rows) is per job.
    RegistrationExecutor* executor = &c.executor;
    if (round_index > 0) {
      if (!local) local = MakeLocalExecutor();
      executor = local.get();
    }
    // One count of work over both paths, so that a polling script sees progress only grow:
    // the executor's postures (and its reading of the reference) first, the images' searches
    // after them; each phase's own counts are scaled into its span.
    const int64_t labelled_units = static_cast<int64_t>(round.plan.todo.size()) + 1;
    const int64_t image_units =
        ImagePostureWorkUnits(static_cast<int64_t>(round.from_images.size()), options);
    const int64_t all_units = labelled_units + image_units;
    RegistrationCounts labelled, imaged;
    if (round_index == 0 || !round.plan.todo.empty()) {
      const PhaseScope phase(c.progress, 0, labelled_units, all_units);
      HANDKIN_ASSIGN_OR_RETURN(labelled, executor->Register(c, round.plan, store));
    }
    if (!round.from_images.empty()) {
      const PhaseScope phase(c.progress, labelled_units, image_units, all_units);
      HANDKIN_ASSIGN_OR_RETURN(
          imaged, RegisterImagePostures(c, reference, round.from_images, options, store));
    }
    total.postures += labelled.postures + imaged.postures;
    total.poses += labelled.poses + imaged.poses;
    from_images += imaged.postures;
    // Only the last round's stale postures are left without poses.
    total.stale = labelled.stale + imaged.stale;
  }
  HANDKIN_ASSIGN_OR_RETURN(const int64_t redrawn, RedrawReviewed(c, reference_name));
  nlohmann::json result{{"postures", total.postures},
                        {"poses", total.poses},
                        {"from_images", from_images},
                        {"stale", total.stale},
                        {"redrawn", redrawn}};
  if (auto flagged = FlaggedBones(c)) result["flagged_bones"] = std::move(*flagged);
  return result;
}

}  // namespace handkin
