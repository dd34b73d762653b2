add_library(handkin_api STATIC
  problem.cc
  records.cc
  json/record_json.cc
  json/report_json.cc
  http.cc
  requests.cc
  router.cc
  multipart.cc
  openapi.cc
  web_form.cc
  routes/route_table.cc
  routes/route_helpers.cc
  routes/document_routes.cc
  routes/hand_routes.cc
  routes/posture_routes.cc
  routes/mocap_routes.cc
  routes/pose_routes.cc
  routes/model_routes.cc
  routes/report_routes.cc
  routes/job_routes.cc
  routes/viewer_routes.cc
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc)
target_include_directories(handkin_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_api PUBLIC handkin_core nlohmann_json::nlohmann_json fmt::fmt PRIVATE spdlog::spdlog handkin_warnings)

# The model viewer (api/viewer/): three.js from the npm registry at the version the lock file
# names (npm ci; nothing third-party is in the repository), embedded into the binary with the
# page and its script.
find_program(NPM npm REQUIRED)
set(viewer_npm ${CMAKE_CURRENT_BINARY_DIR}/viewer-npm)
set(three ${viewer_npm}/node_modules/three)
add_custom_command(
  OUTPUT ${three}/build/three.module.min.js
         ${three}/examples/jsm/controls/OrbitControls.js
         ${three}/examples/jsm/renderers/CSS2DRenderer.js
  COMMAND ${CMAKE_COMMAND} -E make_directory ${viewer_npm}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/viewer/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/viewer/package-lock.json ${viewer_npm}/
  COMMAND ${NPM} ci --prefix ${viewer_npm} --no-audit --no-fund --ignore-scripts --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${three}/build/three.module.min.js
  DEPENDS viewer/package.json viewer/package-lock.json
  COMMENT "npm ci: three.js for the model viewer"
  VERBATIM)
set(viewer_files
  "viewer.html=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html"
  "viewer.js=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js"
  "three.module.min.js=${three}/build/three.module.min.js"
  "OrbitControls.js=${three}/examples/jsm/controls/OrbitControls.js"
  "CSS2DRenderer.js=${three}/examples/jsm/renderers/CSS2DRenderer.js"
  "LICENSE.three.txt=${three}/LICENSE")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
          -DHEADER=api/viewer_assets.h -DNAMESPACE=handkin::api -DFUNCTION=ViewerAssets
          "-DFILES=${viewer_files}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake viewer/viewer.html viewer/viewer.js
          ${three}/build/three.module.min.js ${three}/examples/jsm/controls/OrbitControls.js
          ${three}/examples/jsm/renderers/CSS2DRenderer.js
  COMMENT "Embedding the model viewer"
  VERBATIM)
