handkin_test(service_e2e_test e2e
  service_test.cc)
handkin_test(http_edge_e2e_test e2e
  http_edge_test.cc)
handkin_test(bad_input_e2e_test e2e bad_input_test.cc)
