# The process: the store, the workers and the HTTP listener (handkin_server), the command line
# (handkin_cli) and the handkin binary.
# The migrations, compiled in (server/store/embed_migrations.cmake).
file(GLOB HANDKIN_MIGRATIONS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/migrations/*.sql")
set(HANDKIN_MIGRATIONS_CC "${CMAKE_CURRENT_BINARY_DIR}/store/migrations.cc")
add_custom_command(
  OUTPUT "${HANDKIN_MIGRATIONS_CC}"
  COMMAND ${CMAKE_COMMAND} -DMIGRATIONS_DIR=${PROJECT_SOURCE_DIR}/migrations
          -DOUTPUT=${HANDKIN_MIGRATIONS_CC} -P ${CMAKE_CURRENT_SOURCE_DIR}/store/embed_migrations.cmake
  DEPENDS ${HANDKIN_MIGRATIONS} store/embed_migrations.cmake
  COMMENT "Embedding the SQL migrations")

# handkin_server: the service behind the API - the store (SQLite), the workers, the HTTP
# listener. No command-line code: that is handkin_cli, on top.
add_library(handkin_server STATIC
  store/database.cc
  store/job_store.cc
  store/sha256.cc
  store/user_store.cc
  store/point_store.cc
  store/hand_store.cc
  store/posture_store.cc
  store/pose_store.cc
  store/model_store.cc
  store/mocap_store.cc
  store/file_store.cc
  store/executor_task_store.cc
  service/sqlite_backend.cc
  service/model_cache.cc
  service/workers.cc
  service/jobs/job_kinds.cc
  service/jobs/posture_points.cc
  service/jobs/ingest_job.cc
  service/jobs/registration_job.cc
  service/jobs/image_postures.cc
  service/jobs/fit_job.cc
  service/executor/command.cc
  service/executor/local_executor.cc
  service/executor/slurm_executor.cc
  service/executor/slurm_text.cc
  service/executor/shared_folder.cc
  http/http_server.cc
  "${HANDKIN_MIGRATIONS_CC}"
)
target_include_directories(handkin_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_server
  PUBLIC handkin_api handkin_core Threads::Threads SQLite::SQLite3 OpenSSL::Crypto spdlog::spdlog
  PRIVATE handkin_warnings)

# handkin_cli: the subcommands of the handkin binary (serve runs handkin_server).
add_library(handkin_cli STATIC
  cli/serve_command.cc
  cli/cli_util.cc
  cli/phantom_command.cc
  cli/register_command.cc
  cli/compare_command.cc
  cli/fit_command.cc
  cli/export_command.cc
  cli/mocap_command.cc
  cli/truth_report.cc
  cli/inspect_command.cc
  cli/console_progress.cc
)
target_include_directories(handkin_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_cli PUBLIC handkin_server handkin_core CLI11::CLI11 spdlog::spdlog
  PRIVATE handkin_warnings)

# The version with the commit it was built from (handkin --version), written at every build
# and changed only when the commit does (cmake/WriteVersion.cmake).
set(HANDKIN_VERSION_CC "${CMAKE_CURRENT_BINARY_DIR}/version.cc")
add_custom_target(handkin_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUTPUT=${HANDKIN_VERSION_CC} -P ${PROJECT_SOURCE_DIR}/cmake/WriteVersion.cmake
  BYPRODUCTS "${HANDKIN_VERSION_CC}"
  COMMENT "Stamping the version")

add_executable(handkin main.cc "${HANDKIN_VERSION_CC}")
add_dependencies(handkin handkin_version)
target_link_libraries(handkin PRIVATE handkin_cli handkin_warnings)
