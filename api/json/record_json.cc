#include "api/json/record_json.h"

#include <fmt/format.h>

#include "core/io/json_parse.h"

namespace handkin {

nlohmann::json StoredJson(const std::optional<std::string>& text, nlohmann::json fallback) {
  if (!text) return fallback;
  auto j = ParseJson(*text);
  return j.ok() ? *std::move(j) : fallback;
}

nlohmann::json HandJson(const Hand& h) {
  return {{"id", h.id},
          {"owner", h.owner_id},
          {"name", h.name},
          {"description", h.description},
          {"reference_posture",
           h.reference_posture ? nlohmann::json(*h.reference_posture) : nlohmann::json(nullptr)},
          {"created_at", h.created_at},
          {"label_mapping", h.label_spec ? nlohmann::json(*h.label_spec) : nlohmann::json(nullptr)},
          // Stored by the service from a table it matched; shown as it was answered.
          {"label_table", h.label_table ? nlohmann::json::parse(*h.label_table, nullptr, false)
                                        : nlohmann::json(nullptr)}};
}

StatusOr<NewHand> NewHandFromJson(const nlohmann::json& body) {
  if (!body.contains("name") || !body["name"].is_string() ||
      body["name"].get<std::string>().empty() || body["name"].get<std::string>().size() > 200) {
    return InvalidArgumentError("hand-invalid", "a hand needs a name (a string of 1-200 chars)");
  }
  for (const char* optional : {"description", "reference_posture"}) {
    if (body.contains(optional) && !body[optional].is_string() && !body[optional].is_null()) {
      return InvalidArgumentError("hand-invalid", fmt::format("{} must be a string", optional));
    }
  }
  NewHand hand;
  hand.name = body["name"].get<std::string>();
  if (body.contains("description") && body["description"].is_string())
    hand.description = body["description"].get<std::string>();
  constexpr size_t kMaxDescription = 10000;
  if (hand.description.size() > kMaxDescription) {
    return InvalidArgumentError("hand-invalid",
                                fmt::format("a description has at most {} bytes", kMaxDescription));
  }
  if (body.contains("reference_posture") && body["reference_posture"].is_string())
    hand.reference_posture = body["reference_posture"].get<std::string>();
  HANDKIN_ASSIGN_OR_RETURN(hand.label_spec, LabelMappingFromJson(body));
  return hand;
}

StatusOr<std::optional<std::string>> LabelMappingFromJson(const nlohmann::json& body) {
  if (!body.is_object()) {
    return InvalidArgumentError("labels-mapping-invalid",
                                "the body must be a JSON object {label_mapping}");
  }
  if (!body.contains("label_mapping") || body["label_mapping"].is_null())
    return std::optional<std::string>();
  if (!body["label_mapping"].is_string()) {
    return InvalidArgumentError("labels-mapping-invalid",
                                "label_mapping must be a string (MC1:1,PP1:2,...) or null");
  }
  std::string text = body["label_mapping"].get<std::string>();
  if (text.size() > kMaxLabelMappingBytes) {
    return InvalidArgumentError(
        "labels-mapping-invalid",
        fmt::format("a label mapping has at most {} bytes", kMaxLabelMappingBytes));
  }
  return std::optional<std::string>(std::move(text));
}

nlohmann::json PostureJson(const Posture& p) {
  const auto file = [](const std::optional<FileRef>& f) -> nlohmann::json {
    if (!f) return nullptr;
    return {{"sha256", f->sha256}, {"size_bytes", f->size_bytes}};
  };
  return {{"name", p.name},
          {"labels", file(p.labels)},
          {"image", file(p.image)},
          {"propagated_labels", file(p.propagated)},
          {"label_mapping",
           p.label_mapping ? nlohmann::json(*p.label_mapping) : nlohmann::json(nullptr)},
          {"labels_follow_hand", p.labels_follow_hand},
          {"ingest", StoredJson(p.ingest, nlohmann::json::object())},
          {"ingest_job", p.ingest_job ? nlohmann::json(*p.ingest_job) : nlohmann::json(nullptr)},
          {"registered_bones", p.registered_bones},
          {"updated_at", p.updated_at}};
}

nlohmann::json JobJson(const Job& j) {
  return {{"id", j.id},
          {"kind", j.kind},
          {"hand", j.hand_id ? nlohmann::json(*j.hand_id) : nullptr},
          {"state", NameOf(j.state)},
          {"progress",
           {{"done", j.progress_done}, {"total", j.progress_total}, {"message", j.message}}},
          {"attempts", j.attempts},
          {"cancel_requested", j.cancel_requested},
          {"params", StoredJson(j.params, nlohmann::json::object())},
          {"created_at", j.created_at},
          {"started_at", j.started_at ? nlohmann::json(*j.started_at) : nullptr},
          {"finished_at", j.finished_at ? nlohmann::json(*j.finished_at) : nullptr},
          {"error", StoredJson(j.error, nullptr)},
          {"result", StoredJson(j.result, nullptr)}};
}

}  // namespace handkin
