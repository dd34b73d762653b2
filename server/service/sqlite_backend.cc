#include "server/service/sqlite_backend.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include "api/json/record_json.h"
#include "api/requests.h"
#include "core/export/hand_figure.h"
#include "core/export/osim_bundle.h"
#include "core/export/report.h"
#include "core/hand/label_table.h"
#include "core/io/json_geometry.h"
#include "core/io/json_parse.h"
#include "core/io/model_json.h"
#include "core/io/pose_json.h"
#include "core/mocap/comparison.h"
#include "core/mocap/marker_trajectories.h"
#include "core/mocap/segment_poses_json.h"
#include "core/util/clock.h"
#include "core/volume/volume.h"
#include "server/store/file_store.h"
#include "server/store/hand_store.h"
#include "server/store/job_store.h"
#include "server/store/mocap_store.h"
#include "server/store/model_store.h"
#include "server/store/pose_store.h"
#include "server/store/posture_store.h"
#include "server/store/user_store.h"

namespace handkin {
namespace {

namespace fs = std::filesystem;

// Names of postures (and bones, joints) become parts of URLs and JSON, never paths.
Status CheckName(const std::string& what, const std::string& name) {
  // Names of dots alone ("." "..") read as paths to anybody who joins them onto one.
  const bool ok = !name.empty() && name.size() <= 64 &&
                  std::all_of(name.begin(), name.end(),
                              [](unsigned char c) {
                                return std::isalnum(c) || c == '.' || c == '-' || c == '_';
                              }) &&
                  name.find_first_not_of('.') != std::string::npos;
  if (ok) return Status::Ok();
  return InvalidArgumentError(
      what + "-name-invalid",
      fmt::format("{} name '{}': 1-64 letters, digits, '.', '-' or '_', not only dots", what,
                  name.substr(0, 64)));
}

// An upload's temporary files, removed when the request is done with them unless `paths`
// was cleared (the files were persisted under their content address). Not copyable: a copy
// would remove them twice, the first time too early.
struct RemoveOnExit {
  std::vector<std::string> paths;
  RemoveOnExit() = default;
  explicit RemoveOnExit(std::string path) : paths{std::move(path)} {}
  RemoveOnExit(const RemoveOnExit&) = delete;
  RemoveOnExit& operator=(const RemoveOnExit&) = delete;
  ~RemoveOnExit() {
    std::error_code ec;
    for (const std::string& p : paths)
      if (!p.empty()) fs::remove(p, ec);
  }
};

// Page tokens are offsets into the list's order; opaque to clients.
StatusOr<int64_t> OffsetOf(const api::Page& page) {
  if (page.token.empty()) return int64_t{0};
  auto offset = api::IntegerParam("page_token", page.token, 0, int64_t{1} << 40);
  if (!offset.ok())
    return InvalidArgumentError("query-invalid", "page_token is not one this server gave");
  return offset;
}

// A page from up to page.size + 1 rows (one more tells that another page follows).
template <typename T>
api::Paged<T> Paginate(std::vector<T> items, const api::Page& page, int64_t offset) {
  api::Paged<T> out;
  if (static_cast<int>(items.size()) > page.size) {
    items.pop_back();
    out.next_page_token = std::to_string(offset + page.size);
  }
  out.items = std::move(items);
  return out;
}

Viewer ViewerOf(const api::Principal& who) {
  return {who.id, who.is_admin};
}

// The hand if `who` may see it (its owner, or an admin); kNotFound "hand-not-found" otherwise.
StatusOr<Hand> VisibleHand(Database& db, const api::Principal& who, const std::string& hand) {
  return HandStore(db).Visible(hand, ViewerOf(who));
}

// A problem about an upload names it by what it is, never by where the server keeps it.
Status HidePath(const Status& s, const std::string& path, const std::string& name) {
  return WithMessageReplaced(s, path, name);
}

}  // namespace

StatusOr<std::unique_ptr<SqliteBackend>> SqliteBackend::Open(const std::string& data_dir,
                                                             BackendOptions options) {
  std::error_code ec;
  for (const char* sub : {"files", "tmp"}) {
    fs::create_directories(fs::path(data_dir) / sub, ec);
    if (ec) {
      return UnavailableError("data-dir-unusable",
                              fmt::format("cannot create {}/{}: {}", data_dir, sub, ec.message()));
    }
  }
  // Uploads a crash interrupted were never acknowledged: nothing of them is kept.
  for (const auto& e : fs::directory_iterator(fs::path(data_dir) / "tmp", ec)) fs::remove(e, ec);
  std::unique_ptr<SqliteBackend> b(new SqliteBackend(data_dir, options));
  HANDKIN_RETURN_IF_ERROR(b->Db().status());
  HANDKIN_RETURN_IF_ERROR(b->RemoveUnrecordedFiles());
  return b;
}

Status SqliteBackend::CollectGarbage() {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  std::lock_guard files_lock(files_mutex_);
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> orphans, UnreferencedFiles(*db));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  Files(*db).RemoveBytes(orphans);
  return Status::Ok();
}

Status SqliteBackend::RemoveUnrecordedFiles() {
  HANDKIN_RETURN_IF_ERROR(CollectGarbage());
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  std::lock_guard files_lock(files_mutex_);
  return Files(*db).RemoveUnrecorded();
}

StatusOr<Database*> SqliteBackend::Db() {
  thread_local std::map<std::string, std::unique_ptr<Database>> connections;
  auto& db = connections[DatabasePath()];
  if (!db) {
    HANDKIN_ASSIGN_OR_RETURN(db, Database::Open(DatabasePath()));
  }
  return db.get();
}

FileStore SqliteBackend::Files(Database& db) const {
  return FileStore(db, data_dir_);
}

StatusOr<api::Principal> SqliteBackend::Authenticate(const std::string& token) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const User u, UserStore(*db).Authenticate(token));
  return api::Principal{u.id, u.name, u.is_admin};
}

StatusOr<Hand> SqliteBackend::CreateHand(const api::Principal& who, const NewHand& request) {
  NewHand hand = request;
  hand.owner_id = who.id;
  if (hand.reference_posture)
    HANDKIN_RETURN_IF_ERROR(CheckName("posture", *hand.reference_posture));
  if (hand.label_spec) {
    // Stored as it is written back, so that uploads compare it with their own.
    HANDKIN_ASSIGN_OR_RETURN(const LabelSpec spec, LabelSpec::Parse(*hand.label_spec));
    hand.label_spec = spec.StoredText();
  }
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  return HandStore(*db).Create(hand);
}

StatusOr<api::Paged<Hand>> SqliteBackend::ListHands(const api::Principal& who,
                                                    const api::Page& page) {
  HANDKIN_ASSIGN_OR_RETURN(const int64_t offset, OffsetOf(page));
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(std::vector<Hand> hands,
                           HandStore(*db).ListVisible(ViewerOf(who), page.size + 1, offset));
  return Paginate(std::move(hands), page, offset);
}

StatusOr<Hand> SqliteBackend::GetHand(const api::Principal& who, const std::string& hand) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  return VisibleHand(*db, who, hand);
}

Status SqliteBackend::DeleteHand(const api::Principal& who, const std::string& hand) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  // The files lock before the transaction, in the order every writer of files takes them.
  std::lock_guard files_lock(files_mutex_);
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  HANDKIN_RETURN_IF_ERROR(HandStore(*db).Delete(hand));
  // Its files, unless another hand holds the same bytes (files are shared by content).
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> orphans, UnreferencedFiles(*db));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  Files(*db).RemoveBytes(orphans);
  RemoveStaleExports(*db);
  return Status::Ok();
}

void SqliteBackend::RemoveStaleExports(Database& db) {
  std::error_code ec;
  ModelStore models(db);
  for (const auto& e : fs::directory_iterator(fs::path(data_dir_) / "exports", ec)) {
    // <model>-<labels sha>.osim.zip: kept while its model is.
    const std::string name = e.path().filename().string();
    const StatusOr<bool> kept = models.Exists(name.substr(0, name.find('-')));
    if (kept.ok() && !*kept) fs::remove(e.path(), ec);
  }
}

namespace {

// A label map read as the pipeline will, with `spec`: its grid and the posture's ingest
// summary (bones and voxel counts, problems, the other structures an upload allowed).
StatusOr<std::pair<Grid, nlohmann::json>> SummarizeLabels(const std::string& path,
                                                          const LabelSpec& spec,
                                                          const VolumeLimits& limits) {
  LabelReadOptions read;
  read.require_all_bones = false;
  read.keep_codes = false;  // the counts are what the posture shows
  read.limits = limits;
  read.Use(spec);
  HANDKIN_ASSIGN_OR_RETURN(const LabelVolume volume, ReadLabelVolume(path, read));
  nlohmann::json bones = nlohmann::json::object();
  nlohmann::json problems = nlohmann::json::array();
  for (const BoneInfo& b : AllBones()) {
    const int64_t n = volume.voxel_counts[Index(b.bone)];
    if (n > 0) {
      bones[std::string(b.name)] = n;
    } else {
      problems.push_back(fmt::format("{} has no voxels", b.name));
    }
  }
  if (bones.empty()) {
    return InvalidArgumentError(
        "labels-missing",
        "the label map holds no voxel of any bone; is it the right file and mapping?");
  }
  nlohmann::json ingest = {{"grid", ToJson(volume.grid)}, {"bones", bones}, {"problems", problems}};
  // Other structures the upload said the map holds (other=...), and their size.
  if (spec.other_background || !spec.other_values.empty()) {
    nlohmann::json others = nlohmann::json::array();
    for (const auto& [value, voxels] : volume.unknown_labels)
      others.push_back({{"value", value}, {"voxels", voxels}});
    ingest["other_labels"] = std::move(others);
  }
  return std::pair<Grid, nlohmann::json>(volume.grid, std::move(ingest));
}

// The ingest summary of a label map too large to read whole in a request: its header was
// checked, its voxels will be at the ingest.
nlohmann::json HeaderOnlySummary(const Grid& grid) {
  return {{"grid", ToJson(grid)}, {"validated", "header"}, {"problems", nlohmann::json::array()}};
}

}  // namespace

namespace {

// The specification an upload is read with: its own mapping if it gives one; otherwise the
// hand's labels, with the upload's choice for other values if it makes one (other=background:
// every other value; other=refuse: only those the hand's table names). `uses_hand`: the
// hand's labels were used (the default when it has none) - stored only if they are still the
// hand's; `follows_hand`: the upload said nothing, so the posture is read again when they
// change.
StatusOr<LabelSpec> UploadSpec(const std::optional<std::string>& upload,
                               const std::optional<std::string>& hand, bool* uses_hand,
                               bool* follows_hand) {
  LabelSpec own;
  if (upload) {
    HANDKIN_ASSIGN_OR_RETURN(own, LabelSpec::Parse(*upload));
  }
  *follows_hand = own.IsDefault();
  *uses_hand = !own.mapping;
  if (own.mapping || !hand) return own;
  HANDKIN_ASSIGN_OR_RETURN(LabelSpec spec, LabelSpec::Parse(*hand));
  if (upload) {
    spec.other_background = own.other_background;
    if (!own.other_values.empty()) spec.other_values = own.other_values;
  }
  return spec;
}

}  // namespace

StatusOr<SqliteBackend::CheckedVolume> SqliteBackend::CheckPostureFile(
    const api::PostureUpload& file, const std::optional<std::string>& labels,
    const std::optional<std::string>& hand_spec) {
  const std::string& kind = file.kind;
  const api::Upload& upload = file.upload;
  if (kind != "labels" && kind != "image") {
    return InvalidArgumentError("upload-kind-invalid",
                                fmt::format("a posture has labels and an image, not '{}'", kind));
  }
  if (upload.path.empty() || upload.size == 0)
    return InvalidArgumentError("upload-empty", "the request body is empty");
  CheckedVolume out;
  out.kind = kind;
  out.path = upload.path;
  out.size = upload.size;
  const VolumeLimits limits = UploadLimits();
  const std::string name = "the uploaded " + kind;
  const auto hide = [&](const Status& st) { return HidePath(st, upload.path, name); };
  LabelSpec spec;
  if (kind == "labels") {
    bool uses_hand = false;
    HANDKIN_ASSIGN_OR_RETURN(spec, UploadSpec(labels, hand_spec, &uses_hand, &out.follows_hand));
    out.mapping_text = spec.StoredText();
    if (uses_hand) out.hand_spec = hand_spec.value_or("");
  }
  if (upload.size > options_.full_validation_limit_bytes) {
    // Too large to read whole here: the header's checks now, the voxels' at registration.
    auto h = ReadVolumeHeader(upload.path, limits);
    if (!h.ok()) return hide(h.status());
    out.grid = h->grid;
    if (kind == "labels") {
      out.ingest = HeaderOnlySummary(out.grid);
    }
  } else if (kind == "labels") {
    auto summary = SummarizeLabels(upload.path, spec, limits);
    if (!summary.ok()) return hide(summary.status());
    out.grid = summary->first;
    out.ingest = std::move(summary->second);
  } else {
    auto grid = CheckGreyVolume(upload.path, limits);
    if (!grid.ok()) return hide(grid.status());
    out.grid = *grid;
  }
  // Form parts come unhashed (the HTTP layer hashed the whole multipart body).
  out.sha256 = upload.sha256.empty() ? FileStore::HashOf(upload.path) : upload.sha256;
  return out;
}

StatusOr<Posture> SqliteBackend::PutPostureFile(const api::Principal& who, const std::string& hand,
                                                const std::string& posture, const std::string& kind,
                                                const api::Upload& upload,
                                                const std::optional<std::string>& labels) {
  return PutPostureFiles(who, hand, posture, {{kind, upload}}, labels);
}

StatusOr<Posture> SqliteBackend::PutPostureFiles(const api::Principal& who, const std::string& hand,
                                                 const std::string& posture,
                                                 const std::vector<api::PostureUpload>& files,
                                                 const std::optional<std::string>& labels) {
  // The temporary files do not outlive the request, whatever its outcome.
  RemoveOnExit cleanup;
  for (const api::PostureUpload& f : files) cleanup.paths.push_back(f.upload.path);
  HANDKIN_RETURN_IF_ERROR(CheckName("posture", posture));
  if (files.empty()) return InvalidArgumentError("upload-empty", "no labels or image given");
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const Hand h, VisibleHand(*db, who, hand));
  // Every file checked (the slow part) before anything is stored: all or nothing.
  std::vector<CheckedVolume> checked;
  for (const api::PostureUpload& f : files) {
    HANDKIN_ASSIGN_OR_RETURN(CheckedVolume c, CheckPostureFile(f, labels, h.label_spec));
    for (const CheckedVolume& other : checked) {
      if (other.kind == c.kind) {
        return InvalidArgumentError("multipart-invalid",
                                    fmt::format("the form has two {} files", c.kind));
      }
    }
    // The bytes on disk now, before any lock: only the rename and the rows need one.
    HANDKIN_RETURN_IF_ERROR(FileStore::Sync(c.path));
    checked.push_back(std::move(c));
  }
  HANDKIN_RETURN_IF_ERROR(StoreCheckedVolumes(who, hand, posture, checked));
  cleanup.paths.clear();  // persisted by the store
  return GetPosture(who, hand, posture);
}

namespace {

// What a registration made of the posture (`posture`) or of every posture of the hand, its
// poses and the propagated label maps that go with them, deleted inside the caller's
// transaction: the files they were computed from changed.
Status DropRegistration(Database& db, const std::string& hand,
                        const std::optional<std::string>& posture) {
  PoseStore poses(db);
  HANDKIN_RETURN_IF_ERROR(posture ? poses.DeleteInPosture(hand, *posture) : poses.DeleteAll(hand));
  return PostureStore(db).ClearPropagated(hand, posture, WallClock());
}

// Queues the posture's ingest (point extraction), inside the caller's transaction. An ingest
// still queued for it will read its files as they are when it runs: a second one would only
// do the same work again.
Status QueueIngest(Database& db, const api::Principal& who, const std::string& hand,
                   const std::string& posture) {
  JobStore jobs(db);
  HANDKIN_ASSIGN_OR_RETURN(const bool queued,
                           jobs.IsQueued(JobKind::kIngest, hand, "posture", posture));
  if (queued) return Status::Ok();
  return jobs
      .Enqueue({.kind = std::string(NameOf(JobKind::kIngest)),
                .owner_id = who.id,
                .hand_id = hand,
                .params = nlohmann::json{{"posture", posture}}.dump()})
      .status();
}

}  // namespace

namespace {

// Postures uploaded with an image alone are registered into it from the reference's image: a
// registration without one is refused when it is asked for, not after the labelled postures.
Status CheckImagePathPossible(Database& db, const std::string& hand, const std::string& reference) {
  PostureStore postures(db);
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> image_only, postures.ImageOnly(hand));
  if (image_only.empty()) return Status::Ok();
  HANDKIN_ASSIGN_OR_RETURN(const Posture ref, postures.Get(hand, reference));
  if (ref.image) return Status::Ok();
  return FailedPreconditionError(
      "reference-image-missing",
      fmt::format("{} has no label map: its bones are found in its image by the reference's "
                  "image, and {} has none (upload it, or a label map for {})",
                  image_only.front().name, reference, image_only.front().name));
}

// A label map uploaded for a posture that was registered from its image alone (its
// propagated label map corrected, say) registers that posture again with the hand's last
// successful registration's settings (none: nothing is queued), unless a registration is
// queued already. One queued while another runs waits for it (JobStore::Claim) and registers
// what that one left.
Status QueueRegistrationAgain(Database& db, const api::Principal& who, const std::string& hand) {
  JobStore jobs(db);
  HANDKIN_ASSIGN_OR_RETURN(const bool queued, jobs.AnyQueued(JobKind::kRegistration, hand));
  if (queued) return Status::Ok();
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<Job> last,
                           jobs.LatestSucceeded(JobKind::kRegistration, hand));
  if (!last) return Status::Ok();
  return jobs
      .Enqueue({.kind = std::string(NameOf(JobKind::kRegistration)),
                .owner_id = who.id,
                .hand_id = hand,
                .params = last->params})
      .status();
}

}  // namespace

Status SqliteBackend::StoreCheckedVolumes(const api::Principal& who, const std::string& hand,
                                          const std::string& posture,
                                          const std::vector<CheckedVolume>& files) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  // Files are renamed into files/ and recorded under one lock, so that the collection of
  // unreferenced files never sees a file between its rename and its row.
  std::lock_guard files_lock(files_mutex_);
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_ASSIGN_OR_RETURN(const Hand owner, VisibleHand(*db, who, hand));
  // A label map read with the hand's label table is stored only if the table is still the
  // one it was read with.
  for (const CheckedVolume& c : files) {
    if (c.hand_spec && *c.hand_spec != owner.label_spec.value_or("")) {
      return FailedPreconditionError(
          "hand-labels-changed",
          "the hand's label table changed while the upload was checked: upload it again");
    }
  }

  // The posture's files as stored, read inside the transaction that replaces them: a
  // concurrent upload of its other file is checked against this one or sees it.
  PostureStore postures(*db);
  std::optional<std::string> stored_labels, stored_image;
  bool had_propagated = false;
  if (const StatusOr<Posture> existing = postures.Get(hand, posture); existing.ok()) {
    if (existing->labels) stored_labels = existing->labels->sha256;
    if (existing->image) stored_image = existing->image->sha256;
    had_propagated = existing->propagated.has_value();
  } else if (existing.status().code() != StatusCode::kNotFound) {
    return existing.status();
  }
  const auto find = [&](const char* kind) -> const CheckedVolume* {
    for (const CheckedVolume& c : files)
      if (c.kind == kind) return &c;
    return nullptr;
  };
  const CheckedVolume* new_labels = find("labels");
  const CheckedVolume* new_image = find("image");
  // The grid check: each new file against its new or stored partner.
  std::optional<Grid> labels_grid, image_grid;
  if (new_labels) labels_grid = new_labels->grid;
  if (new_image) image_grid = new_image->grid;
  const VolumeLimits limits = UploadLimits();
  if (!labels_grid && stored_labels && new_image) {
    auto h = ReadVolumeHeader(FilePath(*stored_labels), limits);
    if (!h.ok()) return HidePath(h.status(), FilePath(*stored_labels), "the posture's labels");
    labels_grid = h->grid;
  }
  if (!image_grid && stored_image && new_labels) {
    auto h = ReadVolumeHeader(FilePath(*stored_image), limits);
    if (!h.ok()) return HidePath(h.status(), FilePath(*stored_image), "the posture's image");
    image_grid = h->grid;
  }
  if (labels_grid && image_grid) HANDKIN_RETURN_IF_ERROR(CheckSameGrid(*labels_grid, *image_grid));

  const double now = WallClock();
  FileStore stored = Files(*db);
  for (const CheckedVolume& c : files) {
    HANDKIN_RETURN_IF_ERROR(stored.Keep(c.path, c.sha256, c.size, now));
    HANDKIN_RETURN_IF_ERROR(c.kind == "labels"
                                ? postures.PutLabels(hand, posture, c.sha256, c.mapping_text,
                                                     c.follows_hand, DumpJson(c.ingest), now)
                                : postures.PutImage(hand, posture, c.sha256, now));
  }
  // Poses computed from the files replaced are stale: the posture's go, and all of the
  // hand's when the posture is the reference they are relative to. The next registration
  // computes them again from what is stored now.
  PoseStore poses(*db);
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> references, poses.References(hand));
  const bool is_reference =
      std::find(references.begin(), references.end(), posture) != references.end();
  HANDKIN_RETURN_IF_ERROR(is_reference ? DropRegistration(*db, hand, std::nullopt)
                                       : DropRegistration(*db, hand, posture));
  // Ingest (point extraction) as soon as the posture has its label map; again when its image
  // arrives, since the points come from the grey values.
  if (new_labels || stored_labels) HANDKIN_RETURN_IF_ERROR(QueueIngest(*db, who, hand, posture));
  // A propagated label map replaced by the lab's: the posture is registered from it.
  if (new_labels && had_propagated && !is_reference)
    HANDKIN_RETURN_IF_ERROR(QueueRegistrationAgain(*db, who, hand));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> orphans, UnreferencedFiles(*db));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  stored.RemoveBytes(orphans);
  return Status::Ok();
}

namespace {

nlohmann::json LabelTableJson(const LabelTable& table, const LabelTableMatch& match) {
  nlohmann::json bones = nlohmann::json::array(), others = nlohmann::json::array();
  for (const auto& b : match.bones)
    bones.push_back({{"value", b.value}, {"name", b.name}, {"bone", std::string(NameOf(b.bone))}});
  for (const auto& o : match.others)
    others.push_back({{"value", o.value}, {"name", o.name}, {"why", o.why}});
  return {{"format", table.format},
          {"bones", std::move(bones)},
          {"others", std::move(others)},
          {"label_mapping", match.spec.ToString()}};
}

}  // namespace

StatusOr<nlohmann::json> SqliteBackend::SetLabelTable(const api::Principal& who,
                                                      const std::string& hand,
                                                      const std::optional<api::Upload>& upload) {
  RemoveOnExit cleanup;
  if (upload) cleanup.paths.push_back(upload->path);
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const Hand before, VisibleHand(*db, who, hand));
  if (!upload) return SetHandLabels(who, before, LabelSpec(), nullptr);  // the default, strict
  StatusOr<LabelTable> read = ReadLabelTable(upload->path);
  // The server's own file of the upload: not the client's fault if it cannot be opened.
  if (read.status().reason() == "label-table-unreadable")
    return InternalError("cannot read the uploaded file");
  HANDKIN_ASSIGN_OR_RETURN(const LabelTable table, std::move(read));
  HANDKIN_ASSIGN_OR_RETURN(const LabelTableMatch match, MatchLabelTable(table));
  return SetHandLabels(who, before, match.spec, LabelTableJson(table, match));
}

StatusOr<nlohmann::json> SqliteBackend::SetLabelMapping(const api::Principal& who,
                                                        const std::string& hand,
                                                        const std::optional<std::string>& text) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const Hand before, VisibleHand(*db, who, hand));
  LabelSpec spec;
  if (text) {
    HANDKIN_ASSIGN_OR_RETURN(spec, LabelSpec::Parse(*text));
    // Back to the default is said with null: an empty text is more likely a script's bug.
    if (spec.IsDefault()) {
      return InvalidArgumentError("labels-mapping-invalid",
                                  "the label mapping is empty (null returns to the default)");
    }
  }
  return SetHandLabels(who, before, spec, nullptr);
}

StatusOr<nlohmann::json> SqliteBackend::SetHandLabels(const api::Principal& who, const Hand& before,
                                                      const LabelSpec& spec,
                                                      const nlohmann::json& table) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  const std::string& hand = before.id;
  const std::optional<std::string> spec_text = spec.StoredText();
  nlohmann::json answer = {{"label_mapping", spec_text ? nlohmann::json(*spec_text) : nullptr},
                           {"label_table", table}};
  // The postures that follow the hand's labels: uploaded without labels= or other=. A posture
  // uploaded with a mapping of its own keeps it (even one equal to the hand's), and so does a
  // .seg.nrrd read by its segment names; one whose reading does not change is left.
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> postures, PostureStore(*db).WithLabels(hand));
  std::vector<std::pair<Posture, nlohmann::json>> changed;
  for (const Posture& p : postures) {
    if (!p.labels_follow_hand || p.label_mapping.value_or("") == spec_text.value_or("")) continue;
    const std::string path = FilePath(p.labels->sha256);
    const StatusOr<VolumeHeader> read = ReadVolumeHeader(path, UploadLimits());
    if (!read.ok()) return HidePath(read.status(), path, "the label map of " + p.name);
    const VolumeHeader& header = *read;
    if (!p.label_mapping && !header.segments.empty()) continue;
    // Too large to read whole in a request (as at upload): the ingest reads it with the new
    // labels, and says there if it cannot.
    std::error_code size_error;
    const uintmax_t bytes = std::filesystem::file_size(path, size_error);
    if (!size_error && bytes > static_cast<uintmax_t>(options_.full_validation_limit_bytes)) {
      changed.emplace_back(p, HeaderOnlySummary(header.grid));
      continue;
    }
    // Read again with the new labels before anything changes: a posture that cannot be read
    // with them refuses them, and nothing is changed.
    auto summary = SummarizeLabels(path, spec, UploadLimits());
    if (!summary.ok()) {
      const Status hidden = HidePath(summary.status(), path, "the label map");
      return FailedPreconditionError(
          "label-table-conflict", fmt::format("posture {} cannot be read with {}: {} [{}]", p.name,
                                              table.is_null() ? "these labels" : "this label table",
                                              hidden.message(), hidden.reason()));
    }
    changed.emplace_back(p, std::move(summary->second));
  }
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  // Nothing may have changed meanwhile: the hand's table, or a posture's file or mapping.
  HANDKIN_ASSIGN_OR_RETURN(const Hand now_hand, VisibleHand(*db, who, hand));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<Posture> now, PostureStore(*db).WithLabels(hand));
  const auto same = [](const Posture& a, const Posture& b) {
    return a.name == b.name && a.labels->sha256 == b.labels->sha256 &&
           a.label_mapping == b.label_mapping && a.labels_follow_hand == b.labels_follow_hand;
  };
  if (now_hand.label_spec != before.label_spec || now.size() != postures.size() ||
      !std::equal(now.begin(), now.end(), postures.begin(), same)) {
    return FailedPreconditionError(
        "hand-labels-changed",
        "the hand's postures or label table changed while the table was checked: try again");
  }
  HANDKIN_RETURN_IF_ERROR(HandStore(*db).SetLabels(
      hand, spec_text,
      table.is_null() ? std::nullopt : std::optional<std::string>(DumpJson(table))));
  const double at = WallClock();
  PostureStore store(*db);
  for (const auto& [p, ingest] : changed) {
    HANDKIN_RETURN_IF_ERROR(store.SetLabelSpec(hand, p.name, spec_text, DumpJson(ingest), at));
    HANDKIN_RETURN_IF_ERROR(QueueIngest(*db, who, hand, p.name));
  }
  // Poses came from the bones as the old table named them: stale once any posture is read
  // differently (all of them: the reference's points may have changed).
  if (!changed.empty()) HANDKIN_RETURN_IF_ERROR(DropRegistration(*db, hand, std::nullopt));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  answer["reingested_postures"] = changed.size();
  return answer;
}

StatusOr<std::vector<std::string>> SqliteBackend::UnreferencedFiles(Database& db) const {
  // Ingests and registrations resolve their files when they start and read them later: while
  // one is queued or running nothing is collected (the next store or delete, or the next
  // start, collects it).
  HANDKIN_ASSIGN_OR_RETURN(const bool jobs_reading,
                           JobStore(db).AnyActive({JobKind::kIngest, JobKind::kRegistration}));
  if (jobs_reading) return std::vector<std::string>();
  return Files(db).DropUnreferenced();
}

StatusOr<api::Paged<Posture>> SqliteBackend::ListPostures(const api::Principal& who,
                                                          const std::string& hand,
                                                          const api::Page& page) {
  HANDKIN_ASSIGN_OR_RETURN(const int64_t offset, OffsetOf(page));
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  HANDKIN_ASSIGN_OR_RETURN(std::vector<Posture> postures,
                           PostureStore(*db).List(hand, page.size + 1, offset));
  return Paginate(std::move(postures), page, offset);
}

StatusOr<Posture> SqliteBackend::GetPosture(const api::Principal& who, const std::string& hand,
                                            const std::string& posture) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  return PostureStore(*db).Get(hand, posture);
}

StatusOr<std::string> SqliteBackend::PostureLabelsFile(const api::Principal& who,
                                                       const std::string& hand,
                                                       const std::string& posture,
                                                       bool propagated) {
  HANDKIN_ASSIGN_OR_RETURN(const Posture p, GetPosture(who, hand, posture));
  if (propagated) {
    if (p.propagated) return FilePath(p.propagated->sha256);
    return NotFoundError("propagated-labels-missing",
                         p.labels ? fmt::format("{} has a label map of its own", posture)
                                  : fmt::format("{} has not been registered from its image yet: "
                                                "start a registration",
                                                posture));
  }
  if (p.labels) return FilePath(p.labels->sha256);
  return NotFoundError("labels-missing", p.propagated
                                             ? fmt::format("{} has no label map uploaded; "
                                                           "?propagated=1 gives the propagated one",
                                                           posture)
                                             : fmt::format("{} has no label map", posture));
}

StatusOr<Job> SqliteBackend::StartRegistration(const api::Principal& who, const std::string& hand,
                                               const nlohmann::json& body) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const Hand h, VisibleHand(*db, who, hand));
  std::string reference;
  if (body.contains("reference_posture") && body["reference_posture"].is_string()) {
    reference = body["reference_posture"].get<std::string>();
  } else if (h.reference_posture) {
    reference = *h.reference_posture;
  } else {
    return InvalidArgumentError("reference-posture-missing",
                                "name the reference posture (on the hand or in the request)");
  }
  HANDKIN_ASSIGN_OR_RETURN(nlohmann::json params, api::RegistrationParams(body));
  params["reference_posture"] = reference;
  HANDKIN_RETURN_IF_ERROR(CheckName("posture", reference));
  // One registration of a hand at a time: a second request while one is queued or running
  // is answered with that job (checked and enqueued in one transaction).
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<Job> running,
                           JobStore(*db).FirstActive(JobKind::kRegistration, hand));
  if (running) return *running;
  HANDKIN_ASSIGN_OR_RETURN(const bool found, PostureStore(*db).HasLabels(hand, reference));
  if (!found) {
    return FailedPreconditionError(
        "reference-posture-missing",
        fmt::format("the reference posture {} has no label map yet", reference));
  }
  HANDKIN_RETURN_IF_ERROR(CheckImagePathPossible(*db, hand, reference));
  // Poses relative to another reference cannot be fitted with the new ones: registering
  // against a new reference starts over, every posture registered again.
  PoseStore poses(*db);
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> references, poses.References(hand));
  if (std::any_of(references.begin(), references.end(),
                  [&](const std::string& r) { return r != reference; })) {
    HANDKIN_RETURN_IF_ERROR(DropRegistration(*db, hand, std::nullopt));
  }
  HANDKIN_ASSIGN_OR_RETURN(
      const Job job, JobStore(*db).Enqueue({.kind = std::string(NameOf(JobKind::kRegistration)),
                                            .owner_id = who.id,
                                            .hand_id = hand,
                                            .params = params.dump()}));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return job;
}

StatusOr<api::Paged<nlohmann::json>> SqliteBackend::ListPoses(const api::Principal& who,
                                                              const std::string& hand,
                                                              const api::Page& page) {
  HANDKIN_ASSIGN_OR_RETURN(const int64_t offset, OffsetOf(page));
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PoseRow> rows,
                           PoseStore(*db).List(hand, page.size + 1, offset));
  std::vector<nlohmann::json> poses;
  for (const PoseRow& r : rows) poses.push_back(StoredJson(r.document, nlohmann::json::object()));
  return Paginate(std::move(poses), page, offset);
}

StatusOr<nlohmann::json> SqliteBackend::ReviewPose(const api::Principal& who,
                                                   const std::string& hand,
                                                   const std::string& posture,
                                                   const std::string& bone,
                                                   const PoseReview& review) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  // The propagated map drawn from the old pose is dropped with it (under the files lock, as
  // every change of a file's references).
  std::lock_guard files_lock(files_mutex_);
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  PoseStore poses(*db);
  // Bone names match as everywhere else (case and blanks ignored); rows use the upper case.
  const std::optional<Bone> b = BoneFromName(bone);
  HANDKIN_ASSIGN_OR_RETURN(PoseRow row,
                           poses.Get(hand, posture, b ? std::string(NameOf(*b)) : bone));
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json stored, ParseJson(row.document));
  HANDKIN_ASSIGN_OR_RETURN(nlohmann::json updated, ReviewPoseDocument(stored, review));
  row.document = DumpJson(updated);
  HANDKIN_RETURN_IF_ERROR(poses.Update(hand, row, WallClock()));
  // A posture registered into its image: its propagated map showed the old pose. It is drawn
  // again from the reviewed poses by a registration queued here (RedrawReviewed) - queued
  // whether or not a map is there now, since one a review dropped may not be drawn yet. The
  // old map's bytes go when no registration is active (UnreferencedFiles).
  std::vector<std::string> orphans;
  HANDKIN_ASSIGN_OR_RETURN(const Posture stored_posture, PostureStore(*db).Get(hand, posture));
  if (!stored_posture.labels && stored_posture.image) {
    HANDKIN_RETURN_IF_ERROR(PostureStore(*db).ClearPropagated(hand, posture, WallClock()));
    HANDKIN_RETURN_IF_ERROR(QueueRegistrationAgain(*db, who, hand));
    HANDKIN_ASSIGN_OR_RETURN(orphans, UnreferencedFiles(*db));
  }
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  Files(*db).RemoveBytes(orphans);
  return updated;
}

namespace {

// A marker file is read whole to be parsed; beyond this it is surely not one.
constexpr int64_t kMaxMocapBytes = int64_t{1} << 30;

nlohmann::json MocapSummary(nlohmann::json result, const std::string& hand,
                            const std::string& sha256, const std::string& format) {
  result.erase("poses");
  result["hand"] = hand;
  result["sha256"] = sha256;
  result["format"] = format;
  return result;
}

}  // namespace

StatusOr<nlohmann::json> SqliteBackend::PutMocap(const api::Principal& who, const std::string& hand,
                                                 const api::Upload& upload,
                                                 const SegmentPoseOptions& options,
                                                 const nlohmann::json& params) {
  RemoveOnExit cleanup(upload.path);
  if (upload.path.empty() || upload.size == 0)
    return InvalidArgumentError("upload-empty", "the request body is empty");
  if (upload.size > kMaxMocapBytes) {
    return ResourceExhaustedError(
        "upload-too-large", fmt::format("marker files are limited to {} bytes", kMaxMocapBytes));
  }
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  std::string text;
  {
    std::ifstream f(upload.path, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  HANDKIN_ASSIGN_OR_RETURN(const MarkerTrajectories markers, ParseMarkerFile(text));
  HANDKIN_ASSIGN_OR_RETURN(const SegmentPoses poses, ComputeSegmentPoses(markers, options));
  const std::string format(MarkerFileFormat(text));
  nlohmann::json result = SegmentPosesJson(poses);
  result["markers"] = markers.markers.size();
  result["frames"] = markers.frames.size();

  HANDKIN_RETURN_IF_ERROR(FileStore::Sync(upload.path));
  std::lock_guard files_lock(files_mutex_);
  WriteTransaction tx(*db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  FileStore stored = Files(*db);
  const double now = WallClock();
  HANDKIN_RETURN_IF_ERROR(stored.Keep(upload.path, upload.sha256, upload.size, now));
  cleanup.paths.clear();
  HANDKIN_RETURN_IF_ERROR(MocapStore(*db).Put({.hand_id = hand,
                                               .sha256 = upload.sha256,
                                               .format = format,
                                               .params = params.dump(),
                                               .result = DumpJson(result),
                                               .created_at = now}));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<std::string> orphans, UnreferencedFiles(*db));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  stored.RemoveBytes(orphans);
  return MocapSummary(std::move(result), hand, upload.sha256, format);
}

StatusOr<nlohmann::json> SqliteBackend::GetMocap(const api::Principal& who,
                                                 const std::string& hand) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  HANDKIN_ASSIGN_OR_RETURN(const MocapRow row, MocapStore(*db).Get(hand));
  nlohmann::json result = StoredJson(row.result, nlohmann::json::object());
  nlohmann::json poses = result.value("poses", nlohmann::json::array());
  nlohmann::json out = MocapSummary(std::move(result), hand, row.sha256, row.format);
  out["poses"] = std::move(poses);
  return out;
}

StatusOr<Job> SqliteBackend::StartFit(const api::Principal& who, const std::string& hand,
                                      const nlohmann::json& body) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_RETURN_IF_ERROR(VisibleHand(*db, who, hand).status());
  // Validated now, so a bad request is a 400 and not a failed job.
  nlohmann::json request = body.is_object() ? body : nlohmann::json::object();
  std::string source = "mri";
  if (request.contains("source")) {
    if (!request["source"].is_string() ||
        (request["source"] != "mri" && request["source"] != "mocap")) {
      return InvalidArgumentError("fit-options-invalid", "source is \"mri\" or \"mocap\"");
    }
    source = request["source"].get<std::string>();
    request.erase("source");
  }
  if (source == "mocap" && !request.contains("preset") && !request.contains("rot_limit_deg"))
    request["preset"] = "mocap";
  nlohmann::json params;
  HANDKIN_RETURN_IF_ERROR(FitOptionsFromJson(request, &params).status());
  params["source"] = source;
  HANDKIN_ASSIGN_OR_RETURN(const bool has_poses, source == "mri" ? PoseStore(*db).Any(hand)
                                                                 : MocapStore(*db).Exists(hand));
  if (!has_poses) {
    return FailedPreconditionError(
        "poses-missing", source == "mri"
                             ? "the hand has no bone poses yet: register it first"
                             : "the hand has no motion capture yet: PUT /v1/hands/{hand}/mocap");
  }
  HANDKIN_ASSIGN_OR_RETURN(const Job job,
                           JobStore(*db).Enqueue({.kind = std::string(NameOf(JobKind::kFit)),
                                                  .owner_id = who.id,
                                                  .hand_id = hand,
                                                  .params = params.dump()}));
  return job;
}

StatusOr<ModelRow> SqliteBackend::VisibleModelRow(const api::Principal& who,
                                                  const std::string& model) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  const Status missing = NotFoundError("model-not-found", fmt::format("no model {}", model));
  StatusOr<ModelRow> row = ModelStore(*db).Get(model);
  if (!row.ok()) return row.status().code() == StatusCode::kNotFound ? missing : row.status();
  if (!VisibleHand(*db, who, row->hand_id).ok()) return missing;
  return row;
}

StatusOr<nlohmann::json> SqliteBackend::GetModel(const api::Principal& who,
                                                 const std::string& model) {
  HANDKIN_ASSIGN_OR_RETURN(const ModelRow row, VisibleModelRow(who, model));
  return StoredJson(row.document, nlohmann::json::object());
}

StatusOr<std::shared_ptr<const Model>> SqliteBackend::VisibleModel(const api::Principal& who,
                                                                   const std::string& model) {
  HANDKIN_ASSIGN_OR_RETURN(const ModelRow row, VisibleModelRow(who, model));
  StatusOr<std::shared_ptr<const Model>> decoded = models_.Decode(row);
  // The store's document, not the client's: not a bad request.
  if (!decoded.ok()) {
    return InternalError(
        fmt::format("stored model {} cannot be read: {}", model, decoded.status().message()));
  }
  return decoded;
}

namespace {

// A comparison is of two models (MRI against motion capture, or two fits of one source):
// a model against itself has no difference to test.
Status CheckSources(const Model& first, const Model& second) {
  if (first.id != second.id) return Status::Ok();
  return InvalidArgumentError("comparison-sources-invalid",
                              "?mocap= names the model itself: compare two different models");
}

}  // namespace

StatusOr<nlohmann::json> SqliteBackend::PoseModel(const api::Principal& who,
                                                  const std::string& model,
                                                  const nlohmann::json& request) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> m, VisibleModel(who, model));
  return ModelPoseJson(KinematicsOf(*m), request);
}

StatusOr<Report> SqliteBackend::GetReport(const api::Principal& who, const std::string& model,
                                          const std::optional<std::string>& mocap_model) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> m, VisibleModel(who, model));
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  // Every pose of the model's hand (the model is visible, so its hand is).
  // A stored pose that cannot be read (written by another version, damaged) is left out of
  // the report, not the report refused.
  std::vector<std::string> unreadable;
  HANDKIN_ASSIGN_OR_RETURN(std::vector<PoseRecord> poses,
                           PoseStore(*db).ListRecords(m->hand.value_or(""), unreadable));
  for (const std::string& why : unreadable)
    spdlog::warn("report of model {}: pose {} left out", model, why);
  Report report = BuildReport(*m, std::move(poses));
  if (const StatusOr<Hand> hand = HandStore(*db).Visible(m->hand.value_or(""), ViewerOf(who));
      hand.ok())
    report.hand_name = hand->name;
  if (mocap_model) {
    HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> other,
                             VisibleModel(who, *mocap_model));
    HANDKIN_RETURN_IF_ERROR(CheckSources(*m, *other));
    HANDKIN_ASSIGN_OR_RETURN(report.comparison, CompareModels(*m, *other));
  }
  return report;
}

StatusOr<Comparison> SqliteBackend::GetComparison(const api::Principal& who,
                                                  const std::string& model,
                                                  const std::string& mocap_model) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> mri, VisibleModel(who, model));
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> other,
                           VisibleModel(who, mocap_model));
  HANDKIN_RETURN_IF_ERROR(CheckSources(*mri, *other));
  return CompareModels(*mri, *other);
}

StatusOr<std::optional<std::string>> LatestReferencePosture(Database& db, const std::string& hand) {
  return JobStore(db).LatestSucceededParam(JobKind::kRegistration, hand, "reference_posture");
}

namespace {

// The posture the model's poses are relative to: recorded on the model by its fit, else
// (models fitted before that) the latest successful registration's, else the hand's.
StatusOr<std::string> ReferencePostureOf(Database& db, const Model& model) {
  if (model.reference_posture) return *model.reference_posture;
  const std::string hand = model.hand.value_or("");
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> latest,
                           LatestReferencePosture(db, hand));
  if (latest) return *latest;
  const StatusOr<std::optional<std::string>> own = HandStore(db).ReferencePosture(hand);
  if (own.ok() && *own) return **own;
  return FailedPreconditionError("reference-posture-missing",
                                 "the model's reference posture is not known");
}

// The reference posture's stored label map, and how to read it as it was uploaded.
struct ReferenceLabelMap {
  std::string posture;
  std::string sha256;
  std::string mapping;  // the posture's label specification, "" for the default
  LabelReadOptions read;

  // A file made from this map for `model` under exports/: named by the map's bytes and how
  // they are read, so that a map uploaded again, or read with another mapping, makes anew.
  std::string ExportName(const std::string& model, const char* what) const {
    return fmt::format("{}-{}-{:08x}.{}", model, sha256.substr(0, 16),
                       std::hash<std::string>{}(mapping)&0xffffffffu, what);
  }
};

// `limits`: the server's upload limits (a stored file came from a client).
StatusOr<ReferenceLabelMap> ReferenceLabelMapOf(Database& db, const Model& model,
                                                const VolumeLimits& limits) {
  HANDKIN_ASSIGN_OR_RETURN(const std::string reference, ReferencePostureOf(db, model));
  const StatusOr<Posture> posture = PostureStore(db).Get(model.hand.value_or(""), reference);
  if (!posture.ok() || !posture->labels) {
    return FailedPreconditionError(
        "reference-posture-missing",
        fmt::format("the reference posture {} has no label map any more", reference));
  }
  ReferenceLabelMap out{
      reference, posture->labels->sha256, posture->label_mapping.value_or(""), {}};
  out.read.require_all_bones = false;
  out.read.limits = limits;
  if (posture->label_mapping) {
    HANDKIN_ASSIGN_OR_RETURN(const LabelSpec spec, LabelSpec::Parse(*posture->label_mapping));
    out.read.Use(spec);
  }
  return out;
}

// Writes `bytes` to `path` through a temporary file beside it: a reader never sees half a
// file, and two requests racing each write their own.
Status WriteAtomically(const std::string& path, const std::string& bytes) {
  const std::string temp = fmt::format("{}.{}.tmp", path, NewId());
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out.flush()) {
      std::error_code ec;
      out.close();
      std::filesystem::remove(temp, ec);
      return InternalError("cannot write " + std::filesystem::path(path).filename().string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    return InternalError(fmt::format(
        "cannot store {}: {}", std::filesystem::path(path).filename().string(), ec.message()));
  }
  return Status::Ok();
}

// The reference posture's label map (stored as `file`) as it was uploaded; a problem names
// no server path.
StatusOr<LabelVolume> ReadReference(const std::string& file, const ReferenceLabelMap& map) {
  StatusOr<LabelVolume> labels = ReadLabelVolume(file, map.read);
  if (!labels.ok()) return HidePath(labels.status(), file, "the reference posture's label map");
  return labels;
}

}  // namespace

StatusOr<std::string> SqliteBackend::MadeOnce(const std::string& path,
                                              const std::function<StatusOr<std::string>()>& make) {
  if (std::filesystem::exists(path)) return path;  // made before: no waiting
  // One maker at a time: a page and its report asking at once read the label map once, and
  // a burst of requests cannot each hold a label map in memory.
  std::lock_guard<std::mutex> lock(exports_mutex_);
  if (std::filesystem::exists(path)) return path;
  // A failure is kept too: a label map that cannot be drawn is not read again on every view.
  const std::string failed = path + ".failed";
  if (std::ifstream in(failed); in) {
    const std::string why((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return FailedPreconditionError("export-failed", why);
  }
  StatusOr<std::string> made = InternalError("not made");
  try {
    made = make();
  } catch (const std::exception& e) {  // std::bad_alloc from a label map too large to hold
    made = InternalError(
        fmt::format("{}: {}", std::filesystem::path(path).filename().string(), e.what()));
  }
  std::error_code ec;
  std::filesystem::create_directories(data_dir_ + "/exports", ec);
  if (!made.ok()) {
    spdlog::warn("{}: {}", std::filesystem::path(path).filename().string(),
                 made.status().ToString());
    // What the map itself causes comes again on every try (a map that cannot be read or
    // drawn): kept, answered as one problem. A passing failure (memory, the disk) is not.
    if (made.status().code() == StatusCode::kInternal) return made.status();
    (void)WriteAtomically(failed, made.status().message());
    return FailedPreconditionError("export-failed", made.status().message());
  }
  HANDKIN_RETURN_IF_ERROR(WriteAtomically(path, *made));
  return path;
}

StatusOr<std::string> SqliteBackend::ReportFigure(const api::Principal& who,
                                                  const std::string& model_id) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> model, VisibleModel(who, model_id));
  if (model->source.value_or("mri") == "mocap")
    return FailedPreconditionError("figure-needs-mri", "a MoCap model has no label map to draw");
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const ReferenceLabelMap map,
                           ReferenceLabelMapOf(*db, *model, UploadLimits()));
  const std::string path =
      fmt::format("{}/exports/{}", data_dir_, map.ExportName(model_id, "figure-v1.svg"));
  HANDKIN_ASSIGN_OR_RETURN(const std::string file, MadeOnce(path, [&]() -> StatusOr<std::string> {
                             HANDKIN_ASSIGN_OR_RETURN(const LabelVolume labels,
                                                      ReadReference(FilePath(map.sha256), map));
                             return HandFigureSvg(labels, KinematicsOf(*model));
                           }));
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

StatusOr<std::string> SqliteBackend::ModelMeshesFile(const api::Principal& who,
                                                     const std::string& model_id) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> model, VisibleModel(who, model_id));
  if (model->source.value_or("mri") == "mocap") {
    return FailedPreconditionError("meshes-need-mri",
                                   "a model fitted to motion capture has no segmentation to mesh");
  }
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const ReferenceLabelMap map,
                           ReferenceLabelMapOf(*db, *model, UploadLimits()));
  // The surfaces are the label map's, whatever model of the hand asks: one file for all.
  const std::string path =
      fmt::format("{}/exports/{}", data_dir_, map.ExportName("labels", "meshes-v1.json"));
  return MadeOnce(path, [&]() -> StatusOr<std::string> {
    HANDKIN_ASSIGN_OR_RETURN(const LabelVolume labels, ReadReference(FilePath(map.sha256), map));
    // The bundle's surfaces (the same options): what OpenSim shows, the page shows.
    return BoneMeshesJson(BoneSurfaceMeshes(labels, OsimBundleOptions{}.mesh)).dump();
  });
}

StatusOr<std::string> SqliteBackend::OsimBundleFile(const api::Principal& who,
                                                    const std::string& model_id) {
  HANDKIN_ASSIGN_OR_RETURN(const std::shared_ptr<const Model> decoded, VisibleModel(who, model_id));
  const Model& model = *decoded;
  if (model.source.value_or("mri") == "mocap") {
    return FailedPreconditionError(
        "osim-needs-mri",
        "a model fitted to motion capture has no segmentation for its bodies' meshes and "
        "masses; export the hand's MRI model");
  }
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  HANDKIN_ASSIGN_OR_RETURN(const ReferenceLabelMap map,
                           ReferenceLabelMapOf(*db, model, UploadLimits()));
  const std::string& reference = map.posture;
  const std::string& labels_sha256 = map.sha256;
  // Kept per model and reference label map: a label map uploaded again makes a new bundle.
  const std::string path =
      fmt::format("{}/exports/{}-{}.osim.zip", data_dir_, model_id, labels_sha256.substr(0, 16));
  if (std::filesystem::exists(path)) return path;
  HANDKIN_ASSIGN_OR_RETURN(const LabelVolume labels, ReadReference(FilePath(labels_sha256), map));
  OsimBundleOptions options;
  options.name = "handkin_" + model_id;
  options.credits = fmt::format("handkin model {} of hand {}, reference posture {}", model_id,
                                model.hand.value_or(""), reference);
  // Written beside its final name and renamed: a reader never sees half a zip, and two
  // requests racing each write their own.
  std::error_code ec;
  std::filesystem::create_directories(data_dir_ + "/exports", ec);
  const std::string temp = fmt::format("{}.{}.tmp", path, NewId());
  if (Status written = WriteOsimBundle(KinematicsOf(model), labels, temp, options).status();
      !written.ok()) {
    // The model is as it was fitted: not the request's fault, the model's state (409).
    if (written.reason() == "model-degenerate")
      return FailedPreconditionError(written.reason(), written.message());
    return written;
  }
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    return InternalError(fmt::format("cannot store the bundle: {}", ec.message()));
  }
  return path;
}

StatusOr<Job> SqliteBackend::GetJob(const api::Principal& who, const std::string& id) {
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  const Status missing = NotFoundError("job-not-found", fmt::format("no job {}", id));
  auto job = JobStore(*db).Get(id);
  if (!job.ok()) return missing;
  if (!who.is_admin && job->owner_id != who.id) return missing;
  return job;
}

StatusOr<Job> SqliteBackend::CancelJob(const api::Principal& who, const std::string& id) {
  HANDKIN_RETURN_IF_ERROR(GetJob(who, id).status());
  HANDKIN_ASSIGN_OR_RETURN(Database * db, Db());
  return JobStore(*db).Cancel(id);
}

}  // namespace handkin
