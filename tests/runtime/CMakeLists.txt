# Runtime tests: confidence map, planning, refinement, safety (randomised), tools, agent loop and expert.
russ_add_test(runtime SOURCES confidence_map_test.cpp planner_test.cpp refinement_test.cpp segmentation_test.cpp safety_test.cpp episode_test.cpp success_test.cpp LIBS russ_runtime)
add_dependencies(test_runtime russ)

# Deployed runtime (torch-free): bundles, the robot bridge against a peer process, audit and report.
add_executable(bridge_peer bridge_peer.cpp)
target_link_libraries(bridge_peer PRIVATE russ_deploy_core)
russ_add_test(deploy SOURCES bundle_test.cpp bridge_test.cpp bridge_hostile_test.cpp LIBS russ_deploy_core)
target_compile_definitions(test_deploy PRIVATE RUSS_BRIDGE_PEER="$<TARGET_FILE:bridge_peer>")
add_dependencies(test_deploy bridge_peer)

# The deployed runtime with a tiny model (russ_deploy: libtorch): run == eval outcome, the HTTP server.
if(TARGET russ_deploy)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(RUSS_HTTPLIB_T REQUIRED IMPORTED_TARGET cpp-httplib)
  russ_add_test(deploy_model SOURCES deploy_model_test.cpp LIBS russ_deploy PkgConfig::RUSS_HTTPLIB_T)
  add_dependencies(test_deploy_model russ)  # runs `russ eval --bundle` and `russ run --bundle`
endif()

# The HTTP server against hostile clients, torch-free (a canned ChatEngine, raw sockets): limits, deadlines, 4xx.
russ_add_test(server SOURCES openai_server_test.cpp LIBS russ_deploy_core)
