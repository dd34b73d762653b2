#include "server/store/hand_store.h"

#include <fmt/format.h>

#include "core/util/clock.h"
#include "core/util/ids.h"

namespace handkin {
namespace {

constexpr const char* kColumns =
    "id, owner_id, name, description, reference_posture, created_at, label_spec, label_table";

Hand FromRow(const Statement& s) {
  Hand h;
  h.id = s.Text(0);
  h.owner_id = s.Text(1);
  h.name = s.Text(2);
  h.description = s.Text(3);
  h.reference_posture = s.OptionalText(4);
  h.created_at = s.Real(5);
  h.label_spec = s.OptionalText(6);
  h.label_table = s.OptionalText(7);
  return h;
}

}  // namespace

Status HandStore::SetLabels(const std::string& id, const std::optional<std::string>& spec,
                            const std::optional<std::string>& table) {
  Statement s = db_.Prepare("UPDATE hands SET label_spec = ?, label_table = ? WHERE id = ?");
  s.Bind(1, spec).Bind(2, table).Bind(3, id);
  return s.Run();
}

StatusOr<Hand> HandStore::Create(const NewHand& hand) {
  const std::string id = NewId();
  Statement s = db_.Prepare(
      "INSERT INTO hands (id, owner_id, name, description, reference_posture, created_at, "
      "label_spec) VALUES (?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, id).Bind(2, hand.owner_id).Bind(3, hand.name).Bind(4, hand.description);
  s.Bind(5, hand.reference_posture).Bind(6, WallClock()).Bind(7, hand.label_spec);
  HANDKIN_RETURN_IF_ERROR(s.Run());
  return Visible(id, Viewer{hand.owner_id, false});
}

StatusOr<Hand> HandStore::Visible(const std::string& id, const Viewer& viewer) {
  Statement s = db_.Prepare(
      fmt::format("SELECT {} FROM hands WHERE id = ? AND (owner_id = ? OR ?)", kColumns));
  s.Bind(1, id).Bind(2, viewer.id).Bind(3, viewer.is_admin ? 1 : 0);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return NotFoundError("hand-not-found", fmt::format("no hand {}", id));
  return FromRow(s);
}

StatusOr<std::vector<Hand>> HandStore::ListVisible(const Viewer& viewer, int limit,
                                                   int64_t offset) {
  Statement s = db_.Prepare(fmt::format(
      "SELECT {} FROM hands WHERE owner_id = ? OR ? ORDER BY created_at, id LIMIT ? OFFSET ?",
      kColumns));
  s.Bind(1, viewer.id).Bind(2, viewer.is_admin ? 1 : 0).Bind(3, limit).Bind(4, offset);
  std::vector<Hand> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back(FromRow(s));
  }
  return out;
}

Status HandStore::Delete(const std::string& id) {
  Statement s = db_.Prepare("DELETE FROM hands WHERE id = ?");
  s.Bind(1, id);
  return s.Run();
}

StatusOr<std::optional<std::string>> HandStore::ReferencePosture(const std::string& id) {
  Statement s = db_.Prepare("SELECT reference_posture FROM hands WHERE id = ?");
  s.Bind(1, id);
  HANDKIN_ASSIGN_OR_RETURN(const bool found, s.Step());
  if (!found) return NotFoundError("hand-not-found", fmt::format("no hand {}", id));
  return s.OptionalText(0);
}

}  // namespace handkin
