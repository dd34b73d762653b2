# libFuzzer targets for handkin's parsers of untrusted input (issue 12, "Fuzzing in CI").
#
# A project of its own, not part of the main build: it needs clang (libFuzzer) and compiles
# only the handkin sources these targets reach, with -fsanitize=fuzzer,address,undefined.
# scripts/fuzz.sh configures it into build-fuzz/, builds it and runs every target for a
# bounded time. By hand:
#
#   CC=clang-14 CXX=clang++-14 cmake -S tests/fuzz -B build-fuzz -G Ninja
#   cmake --build build-fuzz -j2
#   build-fuzz/volume_header_fuzzer -max_total_time=30 build-fuzz/corpus/volume_header_fuzzer
#   build-fuzz/volume_header_fuzzer crash-1234...      # reproduce one input
cmake_minimum_required(VERSION 3.25)
project(handkin_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzzers need clang (libFuzzer): CC=clang-14 CXX=clang++-14, "
                      "or run scripts/fuzz.sh")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

get_filename_component(HANDKIN_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
# The same system libraries as the main build (teem, libnifti2, znz, zlib, libdeflate, fmt,
# nlohmann-json, Eigen, Ceres, spdlog, ...), found the same way.
include("${HANDKIN_ROOT}/cmake/HandkinDependencies.cmake")

# Everything compiled here is instrumented: coverage for libFuzzer, ASan, UBSan (a report
# aborts: -fno-sanitize-recover). Only the executables link libFuzzer's main.
set(HANDKIN_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)
add_compile_options(${HANDKIN_FUZZ_FLAGS})
add_link_options(-fsanitize=fuzzer,address,undefined)

# The handkin sources the targets reach, and what those reach in turn (the closure of their
# symbols; core/io/model_json.cc's FitOptionsFromJson lives beside the model JSON writer,
# which needs the fitting code, and so Ceres). A static library: each fuzzer links only the
# objects it needs. When a target stops linking after a change to handkin, add the file
# that defines the missing symbol here.
add_library(handkin_fuzz_sources STATIC
  # util, hand
  ${HANDKIN_ROOT}/core/util/status.cc
  ${HANDKIN_ROOT}/core/util/utf8.cc
  ${HANDKIN_ROOT}/core/util/random.cc
  ${HANDKIN_ROOT}/core/util/statistics.cc
  ${HANDKIN_ROOT}/core/hand/topology.cc
  ${HANDKIN_ROOT}/core/hand/label_mapping.cc
  # label tables (label_table_fuzzer)
  ${HANDKIN_ROOT}/core/hand/bone_names.cc
  ${HANDKIN_ROOT}/core/hand/label_table.cc
  # volumes (volume_header_fuzzer)
  ${HANDKIN_ROOT}/core/volume/grid.cc
  ${HANDKIN_ROOT}/core/volume/nifti_io.cc
  ${HANDKIN_ROOT}/core/volume/nrrd_io.cc
  ${HANDKIN_ROOT}/core/volume/volume_reader.cc
  ${HANDKIN_ROOT}/core/volume/volume_writer.cc
  # JSON and the API's parsers (json_request_fuzzer, multipart_fuzzer, query_path_fuzzer)
  ${HANDKIN_ROOT}/core/io/json_parse.cc
  ${HANDKIN_ROOT}/api/http.cc
  ${HANDKIN_ROOT}/api/problem.cc
  ${HANDKIN_ROOT}/api/requests.cc
  ${HANDKIN_ROOT}/api/multipart.cc
  ${HANDKIN_ROOT}/api/json/record_json.cc
  ${HANDKIN_ROOT}/api/records.cc
  # motion capture (marker_file_fuzzer)
  ${HANDKIN_ROOT}/core/mocap/marker_trajectories.cc
  # FitOptionsFromJson (json_request_fuzzer) and what core/io/model_json.cc needs
  ${HANDKIN_ROOT}/core/io/model_json.cc
  ${HANDKIN_ROOT}/core/io/json_geometry.cc
  ${HANDKIN_ROOT}/core/geometry/rotation.cc
  ${HANDKIN_ROOT}/core/geometry/rigid_transform.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_type.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/shared_starts.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/hinge_1a.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/coupled_hinge_2cia.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/condyloid_2oia.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/oblique_condyloid_2ia.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/saddle_2ona.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/oblique_saddle_2na.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/ball_3oia.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_types/saddle_pivot_3ona.cc
  ${HANDKIN_ROOT}/core/kinematics/joint_axes.cc
  ${HANDKIN_ROOT}/core/kinematics/motion_role.cc
  ${HANDKIN_ROOT}/core/kinematics/forward_kinematics.cc
  ${HANDKIN_ROOT}/core/fitting/pose_set.cc
  ${HANDKIN_ROOT}/core/fitting/model.cc
  ${HANDKIN_ROOT}/core/fitting/hand_fit.cc
  ${HANDKIN_ROOT}/core/fitting/type_selection.cc
  ${HANDKIN_ROOT}/core/fitting/axis_conventions.cc
  ${HANDKIN_ROOT}/core/fitting/joint_observations.cc
  ${HANDKIN_ROOT}/core/fitting/joint_fit.cc
  ${HANDKIN_ROOT}/core/fitting/axis_uncertainty.cc
  ${HANDKIN_ROOT}/core/fitting/joint_refinement.cc
  ${HANDKIN_ROOT}/core/fitting/rotation_fit.cc
  ${HANDKIN_ROOT}/core/fitting/solver_support.cc
  # what the Slurm executor reads (slurm_output_fuzzer)
  ${HANDKIN_ROOT}/server/service/executor/slurm_text.cc
  ${HANDKIN_ROOT}/core/io/pose_json.cc
  ${HANDKIN_ROOT}/core/registration/pose_record.cc
)
target_include_directories(handkin_fuzz_sources PUBLIC "${HANDKIN_ROOT}")
target_link_libraries(handkin_fuzz_sources
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json spdlog::spdlog Ceres::ceres
         handkin_nifti handkin_teem handkin_libdeflate ZLIB::ZLIB Threads::Threads)

# handkin_fuzzer(NAME): NAME.cc, whose LLVMFuzzerTestOneInput takes one input.
set(HANDKIN_FUZZERS
  volume_header_fuzzer multipart_fuzzer json_request_fuzzer query_path_fuzzer marker_file_fuzzer
  label_table_fuzzer slurm_output_fuzzer)
foreach(fuzzer IN LISTS HANDKIN_FUZZERS)
  add_executable(${fuzzer} ${fuzzer}.cc fuzz_checks.h)
  target_link_libraries(${fuzzer} PRIVATE handkin_fuzz_sources)
  target_compile_options(${fuzzer} PRIVATE -Wall -Wextra)
endforeach()
