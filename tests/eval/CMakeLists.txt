russ_add_test(eval SOURCES metrics_test.cpp evaluate_test.cpp copy_probe_test.cpp LIBS russ_eval_core russ_datasets)
