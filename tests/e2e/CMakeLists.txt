handkin_test(service_e2e_test e2e
  service_test.cc)
target_link_libraries(service_e2e_test PRIVATE handkin_server)  # reads the store it ran on
handkin_test(http_edge_e2e_test e2e
  http_edge_test.cc)
handkin_test(bad_input_e2e_test e2e bad_input_test.cc)
target_link_libraries(bad_input_e2e_test PRIVATE SQLite::SQLite3)  # writes hostile rows into a store
handkin_test(viewer_e2e_test e2e viewer_test.cc)  # the page against ModelPoseJson too
# On a one-node Slurm the suite starts itself (scripts/slurm-local.sh): one process, one
# cluster, the tests in turn.
handkin_test_suite(slurm_e2e_test slurm slurm_test.cc)
target_link_libraries(slurm_e2e_test PRIVATE handkin_server)  # reads executor_tasks
