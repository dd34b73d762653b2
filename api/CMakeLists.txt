add_library(handkin_api STATIC problem.cc http.cc requests.cc router.cc v1_routes.cc openapi.cc web_form.cc multipart.cc)
target_include_directories(handkin_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_api PUBLIC handkin_core nlohmann_json::nlohmann_json fmt::fmt PRIVATE spdlog::spdlog handkin_warnings)
