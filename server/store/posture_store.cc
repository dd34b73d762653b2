#include "server/store/posture_store.h"

#include <fmt/format.h>

namespace handkin {
namespace {

constexpr const char* kSelect =
    "SELECT p.hand_id, p.name, p.labels_sha256, lf.size_bytes, p.image_sha256, imf.size_bytes, "
    "p.label_mapping, p.ingest, "
    "(SELECT COUNT(*) FROM poses WHERE hand_id = p.hand_id AND posture = p.name), p.updated_at, "
    "p.labels_follow_hand, p.propagated_sha256, pf.size_bytes, "
    // The posture's latest ingest job, for a script to poll (jobs_by_hand keeps it cheap).
    "(SELECT j.id FROM jobs j WHERE j.hand_id = p.hand_id AND j.kind = 'ingest' AND "
    "json_extract(j.params, '$.posture') = p.name ORDER BY j.created_at DESC, j.rowid DESC "
    "LIMIT 1) "
    "FROM postures p LEFT JOIN files lf ON lf.sha256 = p.labels_sha256 "
    "LEFT JOIN files imf ON imf.sha256 = p.image_sha256 "
    "LEFT JOIN files pf ON pf.sha256 = p.propagated_sha256 WHERE p.hand_id = ?";

Posture FromRow(const Statement& s) {
  const auto file = [&](int column) -> std::optional<FileRef> {
    if (s.IsNull(column)) return std::nullopt;
    return FileRef{s.Text(column), s.IsNull(column + 1) ? 0 : s.Int(column + 1)};
  };
  Posture p;
  p.hand_id = s.Text(0);
  p.name = s.Text(1);
  p.labels = file(2);
  p.image = file(4);
  p.label_mapping = s.OptionalText(6);
  p.ingest = s.IsNull(7) ? "{}" : s.Text(7);
  p.registered_bones = s.Int(8);
  p.updated_at = s.Real(9);
  p.labels_follow_hand = s.Int(10) != 0;
  p.propagated = file(11);
  p.ingest_job = s.OptionalText(13);
  return p;
}

StatusOr<std::vector<Posture>> Rows(Statement& s) {
  std::vector<Posture> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back(FromRow(s));
  }
  return out;
}

}  // namespace

StatusOr<Posture> PostureStore::Get(const std::string& hand, const std::string& name) {
  Statement s = db_.Prepare(std::string(kSelect) + " AND p.name = ?");
  s.Bind(1, hand).Bind(2, name);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return NotFoundError("posture-not-found", fmt::format("no posture {}", name));
  return FromRow(s);
}

StatusOr<std::vector<Posture>> PostureStore::List(const std::string& hand, int limit,
                                                  int64_t offset) {
  Statement s = db_.Prepare(std::string(kSelect) + " ORDER BY p.name LIMIT ? OFFSET ?");
  s.Bind(1, hand).Bind(2, limit).Bind(3, offset);
  return Rows(s);
}

StatusOr<std::vector<Posture>> PostureStore::WithLabels(const std::string& hand) {
  Statement s =
      db_.Prepare(std::string(kSelect) + " AND p.labels_sha256 IS NOT NULL ORDER BY p.name");
  s.Bind(1, hand);
  return Rows(s);
}

StatusOr<bool> PostureStore::HasLabels(const std::string& hand, const std::string& name) {
  Statement s = db_.Prepare(
      "SELECT 1 FROM postures WHERE hand_id = ? AND name = ? AND labels_sha256 IS NOT NULL");
  s.Bind(1, hand).Bind(2, name);
  return s.Step();
}

Status PostureStore::PutLabels(const std::string& hand, const std::string& name,
                               const std::string& sha256, const std::optional<std::string>& mapping,
                               bool follows_hand, const std::string& ingest, double now) {
  Statement p = db_.Prepare(
      "INSERT INTO postures (hand_id, name, labels_sha256, label_mapping, ingest, "
      "created_at, updated_at, labels_follow_hand) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?6, ?7) "
      "ON CONFLICT (hand_id, name) DO UPDATE SET labels_sha256 = ?3, label_mapping = ?4, "
      "ingest = ?5, updated_at = ?6, labels_follow_hand = ?7, propagated_sha256 = NULL");
  p.Bind(1, hand).Bind(2, name).Bind(3, sha256).Bind(4, mapping).Bind(5, ingest).Bind(6, now);
  p.Bind(7, follows_hand ? 1 : 0);
  return p.Run();
}

Status PostureStore::PutImage(const std::string& hand, const std::string& name,
                              const std::string& sha256, double now) {
  Statement p = db_.Prepare(
      "INSERT INTO postures (hand_id, name, image_sha256, created_at, updated_at) "
      "VALUES (?1, ?2, ?3, ?4, ?4) "
      "ON CONFLICT (hand_id, name) DO UPDATE SET image_sha256 = ?3, updated_at = ?4");
  p.Bind(1, hand).Bind(2, name).Bind(3, sha256).Bind(4, now);
  return p.Run();
}

StatusOr<std::vector<Posture>> PostureStore::ImageOnly(const std::string& hand) {
  Statement s = db_.Prepare(std::string(kSelect) +
                            " AND p.labels_sha256 IS NULL AND p.image_sha256 IS NOT NULL "
                            "ORDER BY p.name");
  s.Bind(1, hand);
  return Rows(s);
}

Status PostureStore::SetPropagated(const std::string& hand, const std::string& name,
                                   const std::string& sha256, double now) {
  Statement s = db_.Prepare(
      "UPDATE postures SET propagated_sha256 = ?, updated_at = ? WHERE hand_id = ? AND name = ? "
      "AND labels_sha256 IS NULL");
  s.Bind(1, sha256).Bind(2, now).Bind(3, hand).Bind(4, name);
  return s.Run();
}

Status PostureStore::ClearPropagated(const std::string& hand,
                                     const std::optional<std::string>& name, double now) {
  Statement s = db_.Prepare(
      "UPDATE postures SET propagated_sha256 = NULL, updated_at = ? WHERE hand_id = ? AND "
      "propagated_sha256 IS NOT NULL AND (? IS NULL OR name = ?)");
  s.Bind(1, now).Bind(2, hand).Bind(3, name).Bind(4, name);
  return s.Run();
}

Status PostureStore::SetLabelSpec(const std::string& hand, const std::string& name,
                                  const std::optional<std::string>& spec, const std::string& ingest,
                                  double now) {
  Statement s = db_.Prepare(
      "UPDATE postures SET label_mapping = ?, ingest = ?, updated_at = ? "
      "WHERE hand_id = ? AND name = ?");
  s.Bind(1, spec).Bind(2, ingest).Bind(3, now).Bind(4, hand).Bind(5, name);
  return s.Run();
}

Status PostureStore::SetIngestedPoints(const std::string& hand, const std::string& name,
                                       const std::string& counts, double now) {
  Statement s = db_.Prepare(
      "UPDATE postures SET ingest = json_set(ingest, '$.points', json(?), '$.ingested_at', ?) "
      "WHERE hand_id = ? AND name = ?");
  s.Bind(1, counts).Bind(2, now).Bind(3, hand).Bind(4, name);
  return s.Run();
}

}  // namespace handkin
