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

# The ROS backend end to end (roscore on loopback + `russ sim robot-node`): one process, one CTest test, since
# roscpp allows one ros::init per process and one roscore start is ~3 s.
if(RUSS_HAVE_ROS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(RUSS_ROSCPP_T REQUIRED IMPORTED_TARGET roscpp)
  add_executable(test_ros ros_test.cpp)
  target_link_libraries(test_ros PRIVATE russ_deploy_core russ_ros PkgConfig::RUSS_ROSCPP_T GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_ros PRIVATE RUSS_BINARY="${PROJECT_BINARY_DIR}/russ" RUSS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_ros russ)
  if(TARGET russ_deploy)  # the model path too: the embedded base model as a bundle over ROS
    target_link_libraries(test_ros PRIVATE russ_deploy)
    target_compile_definitions(test_ros PRIVATE RUSS_ROS_TEST_MODEL=1)
  endif()
  add_test(NAME ros COMMAND test_ros)
  set_tests_properties(ros PROPERTIES LABELS runtime TIMEOUT 900)
endif()
