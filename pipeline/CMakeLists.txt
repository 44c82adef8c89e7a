# russ_pipeline: `russ pipeline` — dataset → base → SFT → PPO → evaluation → report over the module libraries,
# with stage bookkeeping so a killed run picks up where it stopped. Links libtorch (through the trainer).
add_library(russ_pipeline pipeline.cpp)
target_include_directories(russ_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
# russ_deploy_core (torch-free) for sha256_file (runtime/bundle.h): the stage config hashes in RUN/config.json.
target_link_libraries(russ_pipeline PUBLIC russ_trainer russ_eval russ_datasets russ_guidelines russ_agent russ_deploy_core)
