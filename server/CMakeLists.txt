# The process: the handkin command line, (later) the HTTP listener, the store and the workers.
# The migrations, compiled in (server/store/embed_migrations.cmake).
file(GLOB HANDKIN_MIGRATIONS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/migrations/*.sql")
set(HANDKIN_MIGRATIONS_CC "${CMAKE_CURRENT_BINARY_DIR}/store/migrations.cc")
add_custom_command(
  OUTPUT "${HANDKIN_MIGRATIONS_CC}"
  COMMAND ${CMAKE_COMMAND} -DMIGRATIONS_DIR=${PROJECT_SOURCE_DIR}/migrations
          -DOUTPUT=${HANDKIN_MIGRATIONS_CC} -P ${CMAKE_CURRENT_SOURCE_DIR}/store/embed_migrations.cmake
  DEPENDS ${HANDKIN_MIGRATIONS} store/embed_migrations.cmake
  COMMENT "Embedding the SQL migrations")

add_library(handkin_server STATIC
  thread_pool.cc
  store/database.cc
  store/job_store.cc
  store/sha256.cc
  store/user_store.cc
  store/point_store.cc
  service/sqlite_backend.cc
  service/workers.cc
  http/http_server.cc
  cli/serve_command.cc
  "${HANDKIN_MIGRATIONS_CC}"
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
target_include_directories(handkin_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_server
  PUBLIC handkin_api handkin_core CLI11::CLI11 Threads::Threads SQLite::SQLite3 OpenSSL::Crypto
  PUBLIC spdlog::spdlog PRIVATE handkin_warnings)

add_executable(handkin main.cc)
target_link_libraries(handkin PRIVATE handkin_server handkin_warnings)
