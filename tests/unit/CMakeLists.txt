handkin_test(core_geometry_test unit
  geometry/rotation_test.cc
  geometry/rotation_mean_test.cc
  geometry/absolute_orientation_test.cc
  geometry/rigid_transform_test.cc
  geometry/triangle_mesh_test.cc)

handkin_test(core_hand_test unit
  hand/topology_test.cc
  hand/label_mapping_test.cc
  hand/label_table_test.cc)

handkin_test(core_util_test unit
  util/status_test.cc
  util/random_test.cc
  util/thread_pool_test.cc)

handkin_test(core_volume_test unit
  volume/volume_read_write_test.cc
  volume/volume_validation_test.cc
  volume/hostile_volume_test.cc
  volume/seg_nrrd_test.cc
  volume/inspect_command_test.cc)

handkin_test(core_phantom_test unit
  phantom/hand_model_test.cc
  phantom/posture_sampler_test.cc
  phantom/phantom_files_test.cc
  phantom/phantom_options_test.cc)

handkin_test(core_kinematics_test unit
  kinematics/joint_axes_test.cc)

handkin_test(core_registration_test unit
  registration/haar_ball_test.cc
  registration/bone_points_test.cc
  registration/registration_test.cc
  registration/phantom_registration_test.cc
  registration/coarse_grid_registration_test.cc
  registration/register_command_test.cc
  registration/label_propagation_test.cc
  registration/review_summary_test.cc)

handkin_test(core_fitting_test unit
  fitting/joint_observations_test.cc
  fitting/joint_types_test.cc
  fitting/fit_command_test.cc
  fitting/axis_uncertainty_test.cc)

# One process for the bound's tests: they share the simulated truth and 100 noise draws' fits.
handkin_test_suite(core_fitting_bound_test unit
  fitting/axis_bound_test.cc)

handkin_test_suite(core_fitting_phantom_test unit
  fitting/phantom_fit_test.cc
  fitting/cmc1_fit_test.cc)

handkin_test_suite(core_fitting_outlier_test unit
  fitting/outlier_fit_test.cc)

handkin_test(server_store_test unit
  store/job_store_test.cc
  store/worker_test.cc
  store/table_stores_test.cc
  store/model_cache_test.cc
  service/slurm_text_test.cc
  service/shared_folder_test.cc
  service/image_batches_test.cc)
target_link_libraries(server_store_test PRIVATE handkin_server)

handkin_test(core_io_test unit
  io/model_io_test.cc)

handkin_test(core_export_test unit
  export/mass_properties_test.cc
  export/report_test.cc
  export/osim_model_test.cc
  export/osim_bundle_test.cc
  export/hand_figure_test.cc)
find_package(PNG REQUIRED)  # reading back the report's headless-Chromium screenshot
target_link_libraries(core_export_test PRIVATE handkin_api pugixml::pugixml PNG::PNG)

handkin_test(api_test unit
  api/parsers_test.cc
  api/problem_test.cc
  api/route_table_test.cc
  api/requests_test.cc)
target_link_libraries(api_test PRIVATE handkin_api)

handkin_test(core_mocap_test unit
  mocap/marker_trajectories_test.cc
  mocap/mocap_test.cc)
target_link_libraries(core_mocap_test PRIVATE handkin_api)

# Registration into unsegmented images: one fixture (a phantom registered from its images).
handkin_test_suite(core_image_registration_test unit registration/image_registration_test.cc)
handkin_test_suite(core_image_search_test unit registration/image_search_test.cc)
