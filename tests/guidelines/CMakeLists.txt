russ_add_test(guidelines SOURCES validator_test.cpp condition_test.cpp retrieval_test.cpp workflow_test.cpp LIBS russ_guidelines)
