# bench_deploy: per-step latency of `russ run` and `russ serve` with a bundle's model (docs/performance.md).
if(TARGET russ_deploy)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(RUSS_HTTPLIB_B REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(bench_deploy bench_deploy.cpp)
  target_link_libraries(bench_deploy PRIVATE russ_deploy PkgConfig::RUSS_HTTPLIB_B)
endif()

# bench_ros: round-trip latency of the robot calls through the ROS backend (bench/ros_latency.sh starts roscore and
# the simulated robot node around it).
if(RUSS_HAVE_ROS)
  add_executable(bench_ros bench_ros.cpp)
  target_link_libraries(bench_ros PRIVATE russ_ros)
endif()
