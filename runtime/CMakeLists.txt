# russ_deploy_core: the deployed runtime without libtorch — bundles (export, SHA-256 manifest, verification),
# the JSON-lines robot bridge (bridge.h, docs/bridge.md), arming / emergency stop / voice, the audit log and
# report, one deployed examination (deploy.h) and the OpenAI-compatible HTTP server over a ChatEngine.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(RUSS_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
# russ_ros: the ROS 1 robot backend and the simulated robot node (ros_backend.h, docs/ros.md) with roscpp and
# the standard message packages from Debian, plus the ROS-free parts (its config, the bag writer). Without
# ROS (RUSS_WITH_ROS=OFF, or the packages missing) the same library says so when asked for a ROS backend.
set(RUSS_ROS_SOURCES ros_config.cpp rosbag_writer.cpp)
if(RUSS_WITH_ROS)
  pkg_check_modules(RUSS_ROSCPP IMPORTED_TARGET roscpp)
  find_path(RUSS_ROS_MSGS_DIR geometry_msgs/PoseStamped.h)
  find_path(RUSS_ROS_VIS_DIR visualization_msgs/MarkerArray.h)
  find_path(RUSS_ROS_NAV_DIR nav_msgs/Path.h)
  find_path(RUSS_ROS_SENSOR_DIR sensor_msgs/PointCloud2.h)
endif()
if(RUSS_WITH_ROS AND RUSS_ROSCPP_FOUND AND RUSS_ROS_MSGS_DIR AND RUSS_ROS_VIS_DIR AND RUSS_ROS_NAV_DIR AND RUSS_ROS_SENSOR_DIR)
  set(RUSS_HAVE_ROS ON CACHE INTERNAL "ROS 1 backend built")
  add_library(russ_ros ${RUSS_ROS_SOURCES} ros_msgs.cpp ros_backend.cpp ros_sim_node.cpp)
  target_link_libraries(russ_ros PUBLIC russ_agent russ_common PRIVATE PkgConfig::RUSS_ROSCPP Threads::Threads)
  message(STATUS "russ: ROS 1 backend ON (roscpp ${RUSS_ROSCPP_VERSION})")
else()
  set(RUSS_HAVE_ROS OFF CACHE INTERNAL "ROS 1 backend built")
  add_library(russ_ros ${RUSS_ROS_SOURCES} ros_unavailable.cpp)
  target_link_libraries(russ_ros PUBLIC russ_agent russ_common)
  if(RUSS_WITH_ROS)
    message(STATUS "russ: ROS 1 backend OFF (roscpp or the message packages not found; scripts/setup.sh installs them)")
  endif()
endif()

add_library(russ_deploy_core
  bundle.cpp
  bridge.cpp
  operator.cpp
  audit.cpp
  deploy.cpp
  openai_server.cpp
)
target_link_libraries(russ_deploy_core PUBLIC russ_agent russ_ros russ_datasets russ_eval_core Threads::Threads
                      PRIVATE OpenSSL::Crypto PkgConfig::RUSS_HTTPLIB)
target_compile_definitions(russ_deploy_core PRIVATE RUSS_VERSION="${PROJECT_VERSION}")

# russ_deploy: the model-facing side (a bundle's model as policy and as the server's chat engine); libtorch.
if(RUSS_WITH_TORCH)
  add_library(russ_deploy bundle_model.cpp)
  target_link_libraries(russ_deploy PUBLIC russ_deploy_core russ_eval)
endif()
