# Runtime tests: confidence map, planning, refinement, safety (randomised), tools, agent loop and expert.
russ_add_test(runtime SOURCES confidence_map_test.cpp planner_test.cpp safety_test.cpp episode_test.cpp LIBS russ_runtime)
add_dependencies(test_runtime russ)
