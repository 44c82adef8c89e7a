russ_add_test(app SOURCES cli_test.cpp LIBS russ_common)
add_dependencies(test_app russ)
