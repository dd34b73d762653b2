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
  routes/job_routes.cc)
target_include_directories(handkin_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_api PUBLIC handkin_core nlohmann_json::nlohmann_json fmt::fmt PRIVATE spdlog::spdlog handkin_warnings)
