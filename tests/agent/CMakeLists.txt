# Agent tests: confidence map, planning, refinement, safety (randomised), tools, agent loop and expert.
russ_add_test(agent SOURCES confidence_map_test.cpp planner_test.cpp refinement_test.cpp segmentation_test.cpp safety_test.cpp episode_test.cpp success_test.cpp LIBS russ_agent)
add_dependencies(test_agent russ)
