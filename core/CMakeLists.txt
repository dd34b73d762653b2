# handkin_core: the method. No HTTP, no SQL, no threads of its own.
add_library(handkin_core STATIC
  util/status.cc
  util/parallel.cc
  util/random.cc
  geometry/rotation.cc
  geometry/rotation_mean.cc
  geometry/rigid_transform.cc
  geometry/absolute_orientation.cc
  geometry/triangle_mesh.cc
  hand/topology.cc
  hand/label_mapping.cc
  volume/grid.cc
  volume/nifti_io.cc
  volume/nrrd_io.cc
  volume/volume_reader.cc
  volume/volume_writer.cc
)
target_include_directories(handkin_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handkin_core
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE handkin_warnings handkin_nifti handkin_teem ZLIB::ZLIB)
