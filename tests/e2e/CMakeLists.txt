handkin_test(service_e2e_test e2e
  service_test.cc)
