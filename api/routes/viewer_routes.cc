// The model viewer (issue 17): GET /v1/models/{model}/viewer, a page that draws the model in
// the browser with three.js, its files under /v1/viewer/, and the bone surfaces it draws.
//
// The page and its files carry no data and need no token (a browser opening a link sends
// none); the page then calls the API with the token the web form keeps in the browser, as any
// client does, so what it shows is what that token may see.
#include <fmt/format.h>

#include <algorithm>

#include "api/routes/route_table.h"
#include "api/viewer_assets.h"

namespace handkin::api {
namespace {

const char* ContentTypeOf(std::string_view name) {
  if (name.ends_with(".html")) return "text/html; charset=utf-8";
  if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
  return "text/plain; charset=utf-8";
}

Status NoSuchFile() {
  return NotFoundError("viewer-file-not-found", "the viewer has no such file");
}

StatusOr<Response> Asset(std::string_view name) {
  const auto files = ViewerAssets();
  const auto it = std::find_if(files.begin(), files.end(),
                               [name](const EmbeddedFile& f) { return f.name == name; });
  if (it == files.end()) return NoSuchFile();
  Response r;
  r.content_type = ContentTypeOf(name);
  r.body = std::string(it->bytes);
  // Built into this binary. The page and its script are asked again each time (a server
  // upgraded is a page upgraded at once); three.js's files change only with the lock file.
  const bool ours = name == "viewer.html" || name == "viewer.js";
  r.headers.push_back({"Cache-Control", ours ? "no-cache" : "public, max-age=3600"});
  return r;
}

}  // namespace

void AppendViewerRoutes(Backend& b, RouteTable* table) {
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}/viewer",
      .summary = "The model in 3D in the browser (three.js): bones, axes by type, a slider per "
                 "coordinate, measured vs modelled postures; asks the API with the web form's "
                 "token",
      .authenticated = false,
      .handler = [](const Call&) -> StatusOr<Response> { return Asset("viewer.html"); },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/viewer/{file}",
      .summary = "The viewer's script and libraries (three.js, its OrbitControls and "
                 "CSS2DRenderer, their licence), built into the server",
      .authenticated = false,
      .handler = [](const Call& c) -> StatusOr<Response> {
        // viewer.html is the page's own route; everything else by its name.
        if (c.Param("file") == "viewer.html") return NoSuchFile();
        return Asset(c.Param("file"));
      },
  });
  table->push_back({
      .method = "GET",
      .path = "/v1/models/{model}/meshes",
      .summary = "The reference posture's bone surfaces for the viewer: {bones: [{bone, "
                 "vertices_mm, triangles}]}, scanner frame, as the .osim bundle has them",
      .offload = true,
      .handler = [&b](const Call& c) -> StatusOr<Response> {
        HANDKIN_ASSIGN_OR_RETURN(const std::string file,
                                 b.ModelMeshesFile(c.who(), c.Param("model")));
        Response out;
        out.body_file = file;
        return out;
      },
  });
}

}  // namespace handkin::api
