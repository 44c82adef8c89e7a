find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_T REQUIRED IMPORTED_TARGET cpp-httplib)
russ_add_test(datasets SOURCES chat_template_test.cpp model_chat_format_test.cpp teacher_client_test.cpp leakage_test.cpp rationale_test.cpp synthetic_tasks_test.cpp builder_test.cpp augment_test.cpp LIBS russ_datasets PkgConfig::HTTPLIB_T)
