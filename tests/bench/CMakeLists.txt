# Benchmarks: programs that print their figures (tests/bench/run.sh runs them). Not tests.
add_library(handkin_bench_support STATIC bench_settings.cc)
target_include_directories(handkin_bench_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_bench_support PUBLIC handkin_core PRIVATE handkin_warnings)

add_executable(registration_bench registration_bench.cc)
target_link_libraries(registration_bench PRIVATE handkin_bench_support handkin_warnings)

add_executable(image_registration_bench image_registration_bench.cc)
target_link_libraries(image_registration_bench PRIVATE handkin_bench_support handkin_warnings)

# The peer baseline is built only where Open3D 0.16 is installed (tests/bench/run.sh installs
# libopen3d-dev).
find_package(Open3D QUIET)  # its version file demands an exact match (0.16.1)
if(Open3D_FOUND)
  target_link_libraries(registration_bench PRIVATE Open3D::Open3D)
  target_compile_definitions(registration_bench PRIVATE HANDKIN_HAVE_OPEN3D)
  message(STATUS "registration_bench: comparing with Open3D ${Open3D_VERSION}")
else()
  message(STATUS "registration_bench: Open3D not found, no peer comparison")
endif()

add_executable(fitting_bench fitting_bench.cc)
target_link_libraries(fitting_bench PRIVATE handkin_test_support handkin_warnings)

add_executable(service_bench service_bench.cc)
target_link_libraries(service_bench PRIVATE handkin_test_support handkin_warnings)
