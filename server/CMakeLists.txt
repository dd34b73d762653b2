# The process: the handkin command line, (later) the HTTP listener, the store and the workers.
add_library(handkin_server STATIC
  thread_pool.cc
  cli/cli_util.cc
  cli/phantom_command.cc
  cli/register_command.cc
  cli/compare_command.cc
  cli/fit_command.cc
  cli/inspect_command.cc
  cli/console_progress.cc
)
target_include_directories(handkin_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_server
  PUBLIC handkin_api handkin_core CLI11::CLI11 Threads::Threads
  PRIVATE handkin_warnings spdlog::spdlog)

add_executable(handkin main.cc)
target_link_libraries(handkin PRIVATE handkin_server handkin_warnings)
