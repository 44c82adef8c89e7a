russ_add_test(eval SOURCES metrics_test.cpp evaluate_test.cpp copy_probe_test.cpp LIBS russ_eval_core russ_datasets)
# EndpointPolicy against russ serve's HTTP layer (russ_deploy_core) on loopback.
russ_add_test(eval_endpoint SOURCES endpoint_policy_test.cpp LIBS russ_eval_core russ_deploy_core)
