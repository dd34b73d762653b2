// The JSON of the domain records (api/records.h), as the API answers with them (docs/design.md,
// section 7; docs/schemas/job.schema.json): one codec per record, and nowhere else.
#pragma once

#include <nlohmann/json.hpp>

#include "api/records.h"
#include "core/util/status.h"

namespace handkin {

// {"id", "owner", "name", "description", "reference_posture", "created_at"}
nlohmann::json HandJson(const Hand& hand);
// POST /v1/hands's body {name (1-200 bytes), description? (at most 10,000), reference_posture?,
// label_mapping?} (null counts as absent); kInvalidArgument "hand-invalid" otherwise. The owner
// is left empty; the mapping is checked by the backend.
StatusOr<NewHand> NewHandFromJson(const nlohmann::json& body);
// The longest label mapping a body may give: 19 bones and a few thousand other values.
inline constexpr size_t kMaxLabelMappingBytes = 64 * 1024;
// A body's "label_mapping": absent or null (none), or a string of at most
// kMaxLabelMappingBytes; kInvalidArgument "labels-mapping-invalid" otherwise.
StatusOr<std::optional<std::string>> LabelMappingFromJson(const nlohmann::json& body);
// {"name", "labels", "image", "label_mapping", "labels_follow_hand", "ingest", "ingest_job",
//  "registered_bones", "updated_at"}
nlohmann::json PostureJson(const Posture& posture);
// {"id", "kind", "hand", "state", "progress", "attempts", "cancel_requested", "params",
//  "created_at", "started_at", "finished_at", "error", "result"}
nlohmann::json JobJson(const Job& job);

// A stored JSON column read back; `fallback` for text that is not JSON (a row written by
// hand, or by an older server).
nlohmann::json StoredJson(const std::optional<std::string>& text, nlohmann::json fallback);

}  // namespace handkin
