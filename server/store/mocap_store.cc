#include "server/store/mocap_store.h"

namespace handkin {

StatusOr<MocapRow> MocapStore::Get(const std::string& hand) {
  Statement s = db_.Prepare(
      "SELECT hand_id, sha256, format, params, result, created_at FROM mocap WHERE hand_id = ?");
  s.Bind(1, hand);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return NotFoundError("mocap-not-found", "the hand has no motion capture recording");
  return MocapRow{s.Text(0), s.Text(1), s.Text(2), s.Text(3), s.Text(4), s.Real(5)};
}

StatusOr<bool> MocapStore::Exists(const std::string& hand) {
  Statement s = db_.Prepare("SELECT 1 FROM mocap WHERE hand_id = ?");
  s.Bind(1, hand);
  return s.Step();
}

Status MocapStore::Put(const MocapRow& m) {
  Statement s = db_.Prepare(
      "INSERT INTO mocap (hand_id, sha256, format, params, result, created_at) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6) ON CONFLICT (hand_id) DO UPDATE SET sha256 = ?2, "
      "format = ?3, params = ?4, result = ?5, created_at = ?6");
  s.Bind(1, m.hand_id).Bind(2, m.sha256).Bind(3, m.format).Bind(4, m.params).Bind(5, m.result);
  s.Bind(6, m.created_at);
  return s.Run();
}

}  // namespace handkin
