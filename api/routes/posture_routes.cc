// /v1/hands/{hand}/postures: a posture's label map and image, uploaded as raw bodies (PUT) or
// together from the web form (POST multipart/form-data); listing and reading postures.
#include <fmt/format.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <string_view>

#include "api/json/record_json.h"
#include "api/multipart.h"
#include "api/requests.h"
#include "api/routes/route_helpers.h"
#include "api/routes/route_table.h"

namespace handkin::api {
namespace {

// The label specification of an upload (core/hand/label_mapping.h's LabelSpec text): the
// mapping given (?labels= or the form's labels_mapping) and the choice for values that are
// no bone (?other= or the form's labels_other: "background" or "refuse").
StatusOr<std::optional<std::string>> LabelSpecText(const std::optional<std::string>& mapping,
                                                   const std::optional<std::string>& other) {
  if (other && *other != "background" && *other != "refuse" && !other->empty()) {
    return InvalidArgumentError(
        "query-invalid",
        "other is background (label values that stand for no bone read as background) or "
        "refuse (the default)");
  }
  std::string text = mapping.value_or("");
  if (other && !other->empty()) text += (text.empty() ? "other=" : ";other=") + *other;
  if (text.empty()) return std::optional<std::string>();
  return std::optional<std::string>(text);
}

// The web form's body: a "posture" field, "labels" and/or "image" files, "labels_mapping".
// The parts' files are removed when the call ends, stored or not (the store keeps copies).
StatusOr<Response> PostForm(Backend& b, const Call& c) {
  const Request& r = c.request;
  HANDKIN_ASSIGN_OR_RETURN(const std::string boundary,
                           MultipartBoundary(r.Header("content-type").value_or("")));
  const std::string dir = std::filesystem::path(r.body_file).parent_path().string();
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<FormPart> parts,
                           SplitMultipart(r.body_file, boundary, dir));
  struct Cleanup {
    const std::vector<FormPart>& parts;
    ~Cleanup() {
      std::error_code ec;
      for (const FormPart& f : parts)
        if (!f.path.empty()) std::filesystem::remove(f.path, ec);
    }
  } cleanup{parts};
  std::string posture;
  std::optional<std::string> mapping, other = QueryParam(r, "other");
  for (const FormPart& f : parts) {
    if (f.name == "posture") posture = f.value;
    if (f.name == "labels_mapping" && !f.value.empty()) mapping = f.value;
    if (f.name == "labels_other" && !f.value.empty()) other = f.value;
  }
  if (!mapping) mapping = QueryParam(r, "labels");
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> spec, LabelSpecText(mapping, other));
  if (posture.empty()) {
    return InvalidArgumentError("multipart-invalid", "the form needs a posture field");
  }
  std::vector<PostureUpload> files;
  for (const FormPart& f : parts) {
    if ((f.name == "labels" || f.name == "image") && !f.path.empty())
      files.push_back({f.name, {f.path, f.size, ""}});
  }
  if (files.empty()) {
    return InvalidArgumentError("multipart-invalid", "the form needs a labels or an image file");
  }
  // Labels and image stored together or not at all.
  HANDKIN_ASSIGN_OR_RETURN(const Posture stored,
                           b.PutPostureFiles(c.who(), c.Param("hand"), posture, files, spec));
  return Response::Json(200, PostureJson(stored));
}

// The extension of a stored label map by its first bytes (the store keeps no file names):
// NRRD's magic, gzip (a .nii.gz - labs compress NIfTI, NRRD compresses inside), else .nii.
std::string LabelsExtension(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<char, 4> head{};
  in.read(head.data(), head.size());
  if (in.gcount() == 4 && std::string_view(head.data(), 4) == "NRRD") return ".nrrd";
  if (in.gcount() >= 2 && static_cast<unsigned char>(head[0]) == 0x1f &&
      static_cast<unsigned char>(head[1]) == 0x8b)
    return ".nii.gz";
  return ".nii";
}

RouteHandler PutFile(Backend& b, std::string kind) {
  return [&b, kind = std::move(kind)](const Call& c) -> StatusOr<Response> {
    HANDKIN_ASSIGN_OR_RETURN(
        const std::optional<std::string> spec,
        LabelSpecText(QueryParam(c.request, "labels"), QueryParam(c.request, "other")));
    HANDKIN_ASSIGN_OR_RETURN(const Upload upload, CheckedUpload(c.request));
    HANDKIN_ASSIGN_OR_RETURN(
        const Posture posture,
        b.PutPostureFile(c.who(), c.Param("hand"), c.Param("posture"), kind, upload, spec));
    return Response::Json(200, PostureJson(posture));
  };
}

}  // namespace

void AppendPostureRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/postures/{posture}/labels",
      .summary = "Upload a posture's label map (.nii, .nii.gz, .nrrd, .seg.nrrd) as the raw "
                 "body; query labels=MC1:1,PP1:2,... overrides the mapping, other=background "
                 "reads values that are no bone (carpals, forearm, skin) as background",
      .body = BodyKind::kFile,
      .handler = PutFile(b, "labels"),
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}/postures/{posture}/labels",
      .summary = "The posture's label map as uploaded; propagated=1: the one registration made "
                 "for a posture uploaded with an image alone (NIfTI, the reference's bones "
                 "carried by their poses onto its grid), to check and correct",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        bool propagated = false;
        if (const std::optional<std::string> flag = QueryParam(c.request, "propagated")) {
          HANDKIN_ASSIGN_OR_RETURN(propagated, BooleanParam("propagated", *flag));
        }
        HANDKIN_ASSIGN_OR_RETURN(
            const std::string file,
            b.PostureLabelsFile(c.who(), c.Param("hand"), c.Param("posture"), propagated));
        Response out;
        // An upload's format is the lab's (NIfTI or NRRD); the propagated map is NIfTI.
        out.content_type = propagated ? "application/gzip" : "application/octet-stream";
        out.headers.push_back({"Content-Disposition",
                               fmt::format("attachment; filename=\"{}_{}\"", c.Param("posture"),
                                           propagated ? std::string("propagated_labels.nii.gz")
                                                      : "labels" + LabelsExtension(file))});
        out.body_file = file;
        return out;
      },
  });
  table->push_back({
      .method = "PUT",
      .path = "/v1/hands/{hand}/postures/{posture}/image",
      .summary = "Upload a posture's grey-value image on the label map's grid; a posture with "
                 "an image alone is registered into it from the reference's label map and "
                 "image (only the reference segmented)",
      .body = BodyKind::kFile,
      .handler = PutFile(b, "image"),
  });
  table->push_back({
      .method = "POST",
      .path = "/v1/hands/{hand}/postures",
      .summary =
          "multipart/form-data: a posture field and labels and/or image files (the web form)",
      .body = BodyKind::kMultipart,
      .handler = [&b](const Call& c) { return PostForm(b, c); },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}/postures",
      .summary = "Postures: files, bones found, problems (page_size 1-1000, default 200)",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Page page, PageOf(c.request, 200, 1000));
        HANDKIN_ASSIGN_OR_RETURN(const Paged<Posture> list,
                                 b.ListPostures(c.who(), c.Param("hand"), page));
        return Response::Json(200, PagedJson("postures", list, PostureJson));
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/hands/{hand}/postures/{posture}",
      .summary = "One posture",
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const Posture posture,
                                 b.GetPosture(c.who(), c.Param("hand"), c.Param("posture")));
        return Response::Json(200, PostureJson(posture));
      },
  });
}

}  // namespace handkin::api
