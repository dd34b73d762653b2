// /v1/hands: create, list, read and delete a hand; its label table or mapping.
#include "api/json/record_json.h"
#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"

namespace handkin::api {

void AppendHandRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "POST",
      .path = "/v1/hands",
      .summary = "Create a hand {name, reference_posture?, description?, label_mapping?}",
      .success = 201,
      .body = BodyKind::kJson,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const NewHand request, NewHandFromJson(body));
        HANDKIN_ASSIGN_OR_RETURN(const Hand hand, b.CreateHand(c.who(), request));
        return Created(HandJson(hand), "/v1/hands/" + hand.id);
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands",
      .summary = "List your hands (page_size 1-500, default 50; page_token)",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const Paged<Hand> hands, b.ListHands(c.who(), page));
        return Response::Json(200, PagedJson("hands", hands, HandJson));
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}",
      .summary = "Read a hand",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Hand hand, b.GetHand(c.who(), c.Param("hand")));
        return Response::Json(200, HandJson(hand));
      },
  });
  table->push_back({
      .method = "DELETE",
      .path = "/v1/hands/{hand}",
      .summary = "Delete a hand with its postures, poses and models",
      .success = 204,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_RETURN_IF_ERROR(b.DeleteHand(c.who(), c.Param("hand")));
        Response r;
        r.status = 204;
        return r;
      },
  });
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/label-table",
      .summary = "The hand's label table (ITK-SNAP label description, 3D Slicer colour table or "
                 "FreeSurfer lookup table) as the raw body, at most 1 MiB: its names matched to "
                 "the bones and shown back; every upload without labels= uses it, and the "
                 "hand's postures are read and ingested again with it",
      .body = BodyKind::kFile,
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Upload upload, CheckedUpload(c.request));
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json answer,
                                 b.SetLabelTable(c.who(), c.Param("hand"), upload));
        return Response::Json(200, answer);
      },
  });
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/label-mapping",
      .summary = "The hand's label mapping {label_mapping: \"MC1:1,PP1:2,...;other=background\" "
                 "| null}, as an upload's labels= (null: the default): every upload without "
                 "labels= uses it, and the hand's postures are read and ingested again with it",
      .body = BodyKind::kJson,
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json body, JsonBody(c.request));
        // Said, not implied: a body without the field must not reset the hand's labels.
        if (!body.contains("label_mapping")) {  // false for a body that is no object
          return InvalidArgumentError("labels-mapping-invalid",
                                      "give {\"label_mapping\": \"MC1:1,...\"} or null");
        }
        HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> mapping,
                                 LabelMappingFromJson(body));
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json answer,
                                 b.SetLabelMapping(c.who(), c.Param("hand"), mapping));
        return Response::Json(200, answer);
      },
  });
  table->push_back({
      .method = "DELETE",
      .path = "/v1/hands/{hand}/label-table",
      .summary = "Back to the default labels (MC1=1 ... PD5=19, other values refused); the "
                 "hand's postures are read and ingested again",
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json answer,
                                 b.SetLabelTable(c.who(), c.Param("hand"), std::nullopt));
        return Response::Json(200, answer);
      },
  });
}

}  // namespace handkin::api
