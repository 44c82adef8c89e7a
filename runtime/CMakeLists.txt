# russ_runtime (core): robot/camera/probe/patient interfaces, the simulator backend, the five tools and
# finish, the safety supervisor, the agent loop with its Policy interface, the expert policy and the
# success check. Free of libtorch by design (layer 3); the deployed runtime (export/run/serve) lives above.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(russ_runtime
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
target_link_libraries(russ_runtime PUBLIC russ_common russ_reward russ_guidelines russ_sim Eigen3::Eigen ${OpenCV_LIBS})

# russ_deploy_core: the deployed runtime without libtorch — bundles (export, SHA-256 manifest, verification),
# the JSON-lines robot bridge (bridge.h, docs/bridge.md), arming / emergency stop / voice, the audit log and
# report, one deployed examination (deploy.h) and the OpenAI-compatible HTTP server over a ChatEngine.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(RUSS_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
add_library(russ_deploy_core
  bundle.cpp
  bridge.cpp
  operator.cpp
  audit.cpp
  deploy.cpp
  openai_server.cpp
)
target_link_libraries(russ_deploy_core PUBLIC russ_runtime russ_datasets russ_eval_core Threads::Threads
                      PRIVATE OpenSSL::Crypto PkgConfig::RUSS_HTTPLIB)
target_compile_definitions(russ_deploy_core PRIVATE RUSS_VERSION="${PROJECT_VERSION}")

# russ_deploy: the model-facing side (a bundle's model as policy and as the server's chat engine); libtorch.
if(RUSS_WITH_TORCH)
  add_library(russ_deploy bundle_model.cpp)
  target_link_libraries(russ_deploy PUBLIC russ_deploy_core russ_eval)
endif()
