# russ_agent: robot/camera/probe/patient interfaces, the simulator backend, the five tools and finish, the
# safety supervisor, the agent loop with its Policy interface, the expert policy and the success check.
# Free of libtorch by design (layer 3); the deployed runtime (runtime/: bundles, backends, server) lives above.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(russ_agent
  confidence_map.cpp
  grid_cholesky.cpp
  planner.cpp
  organ_prior.cpp
  segmentation.cpp
  safety.cpp
  sim_backend.cpp
  tools.cpp
  episode.cpp
  expert.cpp
  success.cpp
  scan.cpp
)
target_link_libraries(russ_agent PUBLIC russ_common russ_reward russ_guidelines russ_sim Eigen3::Eigen ${OpenCV_LIBS})

