#include "server/service/workers.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <mutex>

#include "api/problem.h"
#include "api/requests.h"
#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/io/json_parse.h"
#include "core/io/model_json.h"
#include "core/io/pose_json.h"
#include "core/registration/bone_points.h"
#include "core/registration/registration.h"
#include "core/volume/volume.h"
#include "server/store/point_store.h"
#include "server/store/sha256.h"
#include "server/thread_pool.h"

namespace handkin {
namespace {

// A job's Progress: reports to the queue at most every half second (which renews the lease)
// and turns a cancel request, a lost lease or a stopping server into IsCancelled().
class JobProgress : public Progress {
 public:
  JobProgress(JobStore& jobs, const Job& job, const std::string& worker, double lease,
              const std::atomic<bool>& stopping)
      : jobs_(jobs), job_(job), worker_(worker), lease_(lease), stopping_(stopping) {}

  void Update(int64_t done, int64_t total, std::string_view message) override {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(500)) return;
    last_ = now;
    Report(base_ + done, base_total_ > 0 ? base_total_ : total, message);
  }
  bool IsCancelled() const override { return stop_ || stopping_; }

  // Work is counted across phases: `base` units are done before this phase's.
  void SetPhase(int64_t base, int64_t total) {
    std::lock_guard lock(mutex_);
    base_ = base;
    base_total_ = total;
  }
  void Report(int64_t done, int64_t total, std::string_view message) {
    const Status s = jobs_.Heartbeat(job_.id, worker_, done, total, message, lease_);
    if (!s.ok()) {
      stop_ = true;
      stop_status_ = s;
    }
  }
  const Status& stop_status() const { return stop_status_; }

 private:
  JobStore& jobs_;
  const Job& job_;
  std::string worker_;
  double lease_;
  const std::atomic<bool>& stopping_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_{};
  int64_t base_ = 0, base_total_ = 0;
  std::atomic<bool> stop_{false};
  Status stop_status_;
};

struct PostureFiles {
  std::string name;
  std::string labels, image;  // paths; image may be empty
  std::optional<std::string> mapping;
  std::string points;  // where its point sets are (or go)
};

StatusOr<std::vector<PostureFiles>> PosturesOf(SqliteBackend& backend, Database& db,
                                               const std::string& hand) {
  Statement s = db.Prepare(
      "SELECT name, labels_sha256, image_sha256, label_mapping FROM postures "
      "WHERE hand_id = ? AND labels_sha256 IS NOT NULL ORDER BY name");
  s.Bind(1, hand);
  std::vector<PostureFiles> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    const std::optional<std::string> mapping = s.OptionalText(3);
    // The mapping decides which voxels are which bone: it is part of the points' name.
    const std::string labels_key =
        mapping ? s.Text(1) + "." + Sha256::Of(*mapping).substr(0, 12) : s.Text(1);
    out.push_back({s.Text(0), backend.FilePath(s.Text(1)),
                   s.IsNull(2) ? "" : backend.FilePath(s.Text(2)), mapping,
                   PointSetPath(backend.data_dir(), labels_key, s.IsNull(2) ? "" : s.Text(2))});
  }
  return out;
}

// The posture's bone points: stored by its ingest, or extracted now (and stored).
StatusOr<std::vector<BonePoints>> PointsOf(const PostureFiles& p, const VolumeLimits& limits,
                                           ParallelFor& pool) {
  if (auto stored = ReadPointSets(p.points); stored.ok()) return stored;
  LabelReadOptions read;
  read.require_all_bones = false;
  read.limits = limits;
  if (p.mapping) {
    HANDKIN_ASSIGN_OR_RETURN(read.mapping, LabelMapping::Parse(*p.mapping));
  }
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> points,
                           ReadBonePoints(p.labels, p.image, read, {}, pool));
  if (Status s = WritePointSets(p.points, points); !s.ok())
    spdlog::warn("cannot store points: {}", s.ToString());
  return points;
}

// A posture's ingest: its bone points extracted and stored, their counts shown on the
// posture. Result: {"posture", "points": {bone: count}}.
StatusOr<nlohmann::json> RunIngest(SqliteBackend& backend, Database& db, const Job& job,
                                   JobProgress& progress, ParallelFor& pool) {
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(job.params));
  if (!params.contains("posture") || !params["posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "an ingest names its posture");
  const std::string name = params["posture"].get<std::string>();
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(backend, db, *job.hand_id));
  const auto it = std::find_if(postures.begin(), postures.end(),
                               [&](const PostureFiles& p) { return p.name == name; });
  if (it == postures.end()) {
    return FailedPreconditionError("posture-not-found",
                                   fmt::format("{} has no label map (any more)", name));
  }
  progress.Report(0, 1, "extracting points of " + name);
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points,
                           PointsOf(*it, backend.UploadLimits(), pool));
  nlohmann::json counts = nlohmann::json::object();
  for (const BonePoints& b : points) counts[std::string(NameOf(b.bone))] = b.points.size();
  Statement s = db.Prepare(
      "UPDATE postures SET ingest = json_set(ingest, '$.points', json(?), '$.ingested_at', ?) "
      "WHERE hand_id = ? AND name = ?");
  s.Bind(1, DumpJson(counts)).Bind(2, JobStore::WallClock()).Bind(3, *job.hand_id).Bind(4, name);
  HANDKIN_RETURN_IF_ERROR(s.Run());
  return nlohmann::json{{"posture", name}, {"points", counts}};
}

// Every posture without poses yet (or all, after an interruption: rows are replaced), against
// the reference posture. Result: {"postures": n, "poses": m}.
StatusOr<nlohmann::json> RunRegistration(SqliteBackend& backend, Database& db, const Job& job,
                                         JobProgress& progress, ParallelFor& pool) {
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(job.params));
  // Checked again here: a job queued by an older server (or written by hand) is data too.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json checked, api::RegistrationParams(params));
  if (!params.contains("reference_posture") || !params["reference_posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "a registration names its reference");
  const std::string reference_name = params["reference_posture"].get<std::string>();
  RegistrationOptions options;
  options.repeats = static_cast<int>(checked.value("repeats", int64_t{options.repeats}));
  options.seed = static_cast<uint64_t>(checked.value("seed", static_cast<int64_t>(options.seed)));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(backend, db, *job.hand_id));
  const PostureFiles* reference = nullptr;
  std::vector<const PostureFiles*> todo;
  for (const PostureFiles& p : postures) {
    if (p.name == reference_name) {
      reference = &p;
      continue;
    }
    Statement done = db.Prepare("SELECT COUNT(*) FROM poses WHERE hand_id = ? AND posture = ?");
    done.Bind(1, *job.hand_id).Bind(2, p.name);
    HANDKIN_ASSIGN_OR_RETURN(const bool row, done.Step());
    if (row && done.Int(0) == 0) todo.push_back(&p);
  }
  if (!reference) {
    return FailedPreconditionError("reference-posture-missing",
                                   fmt::format("no label map for {}", reference_name));
  }
  const int64_t total = static_cast<int64_t>(todo.size()) + 1;
  progress.Report(0, total, "reading the reference posture");
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> ref_points,
                           PointsOf(*reference, backend.UploadLimits(), pool));
  std::vector<ReferenceBone> ref;
  for (BonePoints& b : ref_points) ref.push_back(PrepareReferenceBone(std::move(b), options));

  int64_t poses = 0;
  for (size_t i = 0; i < todo.size(); ++i) {
    if (progress.IsCancelled()) return CancelledError("registration stopped");
    progress.Report(static_cast<int64_t>(i) + 1, total, todo[i]->name);
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points,
                             PointsOf(*todo[i], backend.UploadLimits(), pool));
    const std::vector<BonePoseEstimate> estimates =
        RegisterPosture(ref, points, todo[i]->name, options, pool);
    if (progress.IsCancelled()) return CancelledError("registration stopped");
    WriteTransaction tx(db);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    for (const BonePoseEstimate& e : estimates) {
      Statement s = db.Prepare(
          "INSERT INTO poses (hand_id, posture, bone, pose, job_id, updated_at) "
          "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (hand_id, posture, bone) DO UPDATE SET "
          "pose = excluded.pose, job_id = excluded.job_id, updated_at = excluded.updated_at");
      s.Bind(1, *job.hand_id).Bind(2, todo[i]->name).Bind(3, std::string(NameOf(e.bone)));
      s.Bind(4, DumpJson(PoseEstimateJson(e))).Bind(5, job.id).Bind(6, JobStore::WallClock());
      HANDKIN_RETURN_IF_ERROR(s.Run());
      ++poses;
    }
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
  }
  return nlohmann::json{{"postures", todo.size()}, {"poses", poses}};
}

// The hand's poses fitted with the job's options; the model stored under the job's id.
StatusOr<nlohmann::json> RunFit(Database& db, const Job& job, JobProgress& progress,
                                ParallelFor& pool) {
  HANDKIN_ASSIGN_OR_RETURN(nlohmann::json params, ParseJson(job.params));
  const std::string source = params.value("source", "mri");
  params.erase("source");
  HANDKIN_ASSIGN_OR_RETURN(const HandFitOptions options, FitOptionsFromJson(params));
  nlohmann::json doc = {{"poses", nlohmann::json::array()}};
  if (source == "mocap") {
    // The recording's segment poses, as computed when it was uploaded.
    Statement s = db.Prepare("SELECT result FROM mocap WHERE hand_id = ?");
    s.Bind(1, *job.hand_id);
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return FailedPreconditionError("poses-missing", "the motion capture is gone");
    HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json recording, ParseJson(s.Text(0)));
    doc["poses"] = recording.value("poses", nlohmann::json::array());
  } else {
    Statement s = db.Prepare("SELECT pose FROM poses WHERE hand_id = ? ORDER BY posture, bone");
    s.Bind(1, *job.hand_id);
    while (true) {
      HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      HANDKIN_ASSIGN_OR_RETURN(nlohmann::json pose, ParseJson(s.Text(0)));
      doc["poses"].push_back(std::move(pose));
    }
  }
  PoseSet poses;
  HANDKIN_RETURN_IF_ERROR(poses.AddJson(doc));
  HANDKIN_ASSIGN_OR_RETURN(const HandFit fit, FitHand(poses, options, pool, progress));
  const std::vector<FingerChainFit> chains = FitFingerChains(fit, poses, {}, pool);
  const std::string model_id = job.id;  // one model per job, however often it runs
  std::optional<std::string> reference;
  if (source == "mri") {
    HANDKIN_ASSIGN_OR_RETURN(reference, LatestReferencePosture(db, *job.hand_id));
  }
  nlohmann::json model = ModelJson(fit, poses,
                                   {.id = model_id,
                                    .hand = *job.hand_id,
                                    .chains = &chains,
                                    .reference_posture = reference.value_or("")});
  model["source"] = source;
  Statement put = db.Prepare(
      "INSERT INTO models (id, hand_id, job_id, request, model, created_at) "
      "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET model = excluded.model");
  put.Bind(1, model_id).Bind(2, *job.hand_id).Bind(3, job.id).Bind(4, job.params);
  put.Bind(5, DumpJson(model)).Bind(6, JobStore::WallClock());
  HANDKIN_RETURN_IF_ERROR(put.Run());
  return nlohmann::json{{"model", model_id}, {"dof", fit.dof}};
}

}  // namespace

void RunJob(SqliteBackend& backend, const Job& job, const std::string& worker,
            const WorkerOptions& options, const std::atomic<bool>& stopping) {
  auto db = backend.Db();
  if (!db.ok()) {
    spdlog::error("worker {}: {}", worker, db.status().ToString());
    return;  // the lease runs out and another worker takes the job
  }
  JobStore jobs(**db);
  JobProgress progress(jobs, job, worker, options.lease_seconds, stopping);
  ThreadPool pool(options.threads_per_worker);
  // A job's failure is the job's: an exception or a refused allocation fails it with a
  // problem, and the worker goes on to the next.
  StatusOr<nlohmann::json> result = InternalError("the job did not run");
  try {
    result = InvalidArgumentError("job-kind-unknown",
                                  fmt::format("no worker runs jobs of kind '{}'", job.kind));
    if (job.kind == "ingest") {
      result = RunIngest(backend, **db, job, progress, pool);
    } else if (job.kind == "registration") {
      result = RunRegistration(backend, **db, job, progress, pool);
    } else if (job.kind == "fit") {
      result = RunFit(**db, job, progress, pool);
    }
  } catch (const std::bad_alloc&) {
    result = ResourceExhaustedError("job-out-of-memory",
                                    "the job needed more memory than the server could give");
  } catch (const std::exception& e) {
    spdlog::error("worker {}: job {}: {}", worker, job.id, e.what());
    result = InternalError(fmt::format("the job stopped on an unexpected error: {}", e.what()));
  }
  Status recorded;
  if (stopping && !result.ok()) {
    recorded = jobs.Release(job.id, worker);
  } else if (progress.stop_status().code() == StatusCode::kCancelled) {
    recorded = jobs.AcknowledgeCancel(job.id, worker);
  } else if (progress.stop_status().reason() == "job-lease-lost") {
    return;  // another worker has it now
  } else if (result.ok()) {
    recorded = jobs.Succeed(job.id, worker, DumpJson(*result));
  } else {
    recorded = jobs.Fail(job.id, worker, DumpJson(api::ProblemJson(result.status())));
  }
  if (!recorded.ok()) spdlog::warn("worker {}: job {}: {}", worker, job.id, recorded.ToString());
}

WorkerPool::WorkerPool(SqliteBackend& backend, WorkerOptions options)
    : backend_(backend), options_(options) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (options_.workers < 1) options_.workers = cores;
  if (options_.threads_per_worker < 1) options_.threads_per_worker = cores;
}

WorkerPool::~WorkerPool() {
  Stop();
}

void WorkerPool::Start() {
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this, i] { Loop(i); });
}

void WorkerPool::Stop() {
  stopping_ = true;
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void WorkerPool::Loop(int index) {
  const std::string worker = fmt::format("{}-w{}", NewId().substr(0, 8), index);
  std::chrono::steady_clock::time_point last_collection{};
  while (!stopping_) {
    auto db = backend_.Db();
    StatusOr<std::optional<Job>> job = db.ok()
                                           ? JobStore(**db).Claim(worker, options_.lease_seconds)
                                           : StatusOr<std::optional<Job>>(db.status());
    if (!job.ok()) spdlog::warn("worker {}: {}", worker, job.status().ToString());
    if (job.ok() && job->has_value()) {
      try {
        RunJob(backend_, **job, worker, options_, stopping_);
      } catch (const std::exception& e) {  // recording the outcome failed: the lease runs out
        spdlog::error("worker {}: {}", worker, e.what());
      }
      continue;
    }
    // Idle: files replaced or deleted while jobs ran are collected now (at most every 2 s).
    const auto now = std::chrono::steady_clock::now();
    if (index == 0 && now - last_collection > std::chrono::seconds(2)) {
      last_collection = now;
      if (Status s = backend_.CollectGarbage(); !s.ok())
        spdlog::warn("worker {}: collecting files: {}", worker, s.ToString());
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(options_.idle_poll_seconds));
  }
}

}  // namespace handkin
