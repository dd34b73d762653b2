// The model viewer's files (api/viewer/: its page and script, and three.js with the two
// add-ons it uses, from the npm registry at the version package-lock.json locks), embedded
// into the binary at build time by cmake/EmbedFiles.cmake: the page works offline, with no
// CDN, and the server reads no file to serve it.
#pragma once

#include <span>
#include <string_view>

namespace handkin::api {

struct EmbeddedFile {
  std::string_view name;   // "viewer.js", "three.module.min.js", ...
  std::string_view bytes;  // as the file was at build time
};

std::span<const EmbeddedFile> ViewerAssets();

}  // namespace handkin::api
