russ_add_test(common SOURCES config_test.cpp source_map_test.cpp files_test.cpp text_test.cpp hostile_input_test.cpp LIBS russ_common)
