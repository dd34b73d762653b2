find_package(GTest REQUIRED)
include(GoogleTest)

# handkin_test(NAME LABEL sources...): one GoogleTest binary; every TEST is a ctest test
# carrying LABEL (unit, api, e2e), so `ctest -L unit` runs a subset.
function(handkin_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE handkin_test_support handkin_warnings)
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 120)
endfunction()

# A suite whose tests share one expensive fixture (a whole-hand fit): one ctest test, one
# process, so the fixture is built once.
function(handkin_test_suite name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE handkin_test_support handkin_warnings)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS ${label})
endfunction()

add_library(handkin_test_support STATIC support/temp_dir.cc support/volumes.cc
  support/server_process.cc support/osim_checks.cc support/headless_browser.cc
  support/axis_bound.cc)
target_include_directories(handkin_test_support PUBLIC ${PROJECT_SOURCE_DIR})
# Only the core: a test that needs the API, the store or the service links it itself; the
# end-to-end tests run the handkin binary (HANDKIN_BINARY), built before them.
target_link_libraries(handkin_test_support
  PUBLIC handkin_core GTest::gtest GTest::gtest_main GTest::gmock
  PRIVATE handkin_warnings pugixml::pugixml PkgConfig::LIBZIP)
target_compile_definitions(handkin_test_support PUBLIC
  HANDKIN_BINARY="$<TARGET_FILE:handkin>"
  HANDKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(handkin_test_support handkin)

add_subdirectory(unit)
add_subdirectory(e2e)
if(HANDKIN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The layering rule of docs/design.md: no include runs up (core never includes api/ or
# server/, a core folder never one ranked above it). Fails on the first new upward arrow.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layers_include_no_upward_arrow
  COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check-layers.py ${PROJECT_SOURCE_DIR})
set_tests_properties(layers_include_no_upward_arrow PROPERTIES LABELS unit)
