# handkin: MRI scans of one hand in many postures -> a skeletal movement model.
# One build: handkin_core (the method), handkin_api (HTTP API), the handkin binary, the tests.
cmake_minimum_required(VERSION 3.25)
project(handkin VERSION 0.1.0 LANGUAGES C CXX ASM)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(HANDKIN_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(HANDKIN_BUILD_TESTS "Build the tests" ON)
option(HANDKIN_BUILD_BENCHMARKS "Build the benchmarks in tests/bench" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/HandkinDependencies.cmake)

# Warnings for our own code only; third-party headers come in as SYSTEM includes.
add_library(handkin_warnings INTERFACE)
target_compile_options(handkin_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wimplicit-fallthrough -Wno-missing-field-initializers
  $<$<BOOL:${HANDKIN_WERROR}>:-Werror>)

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(server)

if(HANDKIN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
