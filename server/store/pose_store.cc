#include "server/store/pose_store.h"

#include <fmt/format.h>

#include "core/io/json_parse.h"
#include "core/io/pose_json.h"

namespace handkin {
namespace {

// The rows of a statement that selects posture, bone, pose.
StatusOr<std::vector<PoseRow>> Rows(Statement& s) {
  std::vector<PoseRow> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back({s.Text(0), s.Text(1), s.Text(2)});
  }
  return out;
}

}  // namespace

StatusOr<std::vector<PoseRow>> PoseStore::List(const std::string& hand, int limit, int64_t offset) {
  Statement s = db_.Prepare(
      "SELECT posture, bone, pose FROM poses WHERE hand_id = ? ORDER BY posture, bone "
      "LIMIT ? OFFSET ?");
  s.Bind(1, hand).Bind(2, limit).Bind(3, offset);
  return Rows(s);
}

StatusOr<std::vector<PoseRecord>> PoseStore::ListRecords(const std::string& hand,
                                                         std::vector<std::string>& unreadable) {
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PoseRow> rows, List(hand));
  std::vector<PoseRecord> out;
  out.reserve(rows.size());
  for (const PoseRow& r : rows) {
    StatusOr<nlohmann::json> document = ParseJson(r.document);
    StatusOr<PoseRecord> pose =
        document.ok() ? PoseRecordFromJson(*document) : StatusOr<PoseRecord>(document.status());
    if (pose.ok())
      out.push_back(std::move(*pose));
    else
      unreadable.push_back(fmt::format("{}/{}: {}", r.posture, r.bone, pose.status().ToString()));
  }
  return out;
}

StatusOr<PoseRow> PoseStore::Get(const std::string& hand, const std::string& posture,
                                 const std::string& bone) {
  Statement s =
      db_.Prepare("SELECT pose FROM poses WHERE hand_id = ? AND posture = ? AND bone = ?");
  s.Bind(1, hand).Bind(2, posture).Bind(3, bone);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) {
    return NotFoundError("pose-not-found", fmt::format("no pose of {} in {}", bone, posture));
  }
  return PoseRow{posture, bone, s.Text(0)};
}

Status PoseStore::Put(const std::string& hand, const PoseRow& pose, const std::string& job,
                      double now) {
  Statement s = db_.Prepare(
      "INSERT INTO poses (hand_id, posture, bone, pose, job_id, updated_at) "
      "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (hand_id, posture, bone) DO UPDATE SET "
      "pose = excluded.pose, job_id = excluded.job_id, updated_at = excluded.updated_at");
  s.Bind(1, hand).Bind(2, pose.posture).Bind(3, pose.bone).Bind(4, pose.document);
  s.Bind(5, job).Bind(6, now);
  return s.Run();
}

Status PoseStore::Update(const std::string& hand, const PoseRow& pose, double now) {
  Statement s = db_.Prepare(
      "UPDATE poses SET pose = ?, updated_at = ? WHERE hand_id = ? AND posture = ? AND bone = ?");
  s.Bind(1, pose.document).Bind(2, now).Bind(3, hand).Bind(4, pose.posture).Bind(5, pose.bone);
  return s.Run();
}

StatusOr<std::vector<PoseRow>> PoseStore::ListInPosture(const std::string& hand,
                                                        const std::string& posture) {
  Statement s = db_.Prepare(
      "SELECT posture, bone, pose FROM poses WHERE hand_id = ? AND posture = ? ORDER BY bone");
  s.Bind(1, hand).Bind(2, posture);
  return Rows(s);
}

StatusOr<int64_t> PoseStore::CountInPosture(const std::string& hand, const std::string& posture) {
  Statement s = db_.Prepare("SELECT COUNT(*) FROM poses WHERE hand_id = ? AND posture = ?");
  s.Bind(1, hand).Bind(2, posture);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  return row ? s.Int(0) : 0;
}

Status PoseStore::DeleteInPosture(const std::string& hand, const std::string& posture) {
  Statement s = db_.Prepare("DELETE FROM poses WHERE hand_id = ? AND posture = ?");
  s.Bind(1, hand).Bind(2, posture);
  return s.Run();
}

Status PoseStore::DeleteAll(const std::string& hand) {
  Statement s = db_.Prepare("DELETE FROM poses WHERE hand_id = ?");
  s.Bind(1, hand);
  return s.Run();
}

StatusOr<bool> PoseStore::Any(const std::string& hand) {
  Statement s = db_.Prepare("SELECT 1 FROM poses WHERE hand_id = ? LIMIT 1");
  s.Bind(1, hand);
  return s.Step();
}

StatusOr<std::vector<std::string>> PoseStore::References(const std::string& hand) {
  Statement s = db_.Prepare(
      "SELECT DISTINCT json_extract(j.params, '$.reference_posture') FROM poses p "
      "JOIN jobs j ON j.id = p.job_id WHERE p.hand_id = ?");
  s.Bind(1, hand);
  std::vector<std::string> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    if (!s.IsNull(0)) out.push_back(s.Text(0));
  }
  return out;
}

}  // namespace handkin
