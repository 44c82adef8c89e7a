russ_add_test(pipeline SOURCES pipeline_test.cpp LIBS russ_pipeline)
