# russ_rollout: PPO experience from the current policy — batched KV-cache sampling in step mode (trace contexts)
# and episode mode (the policy drives the simulator, the expert gives the reference), dense-reward scoring,
# the policy/value forward pass and reference log-probabilities with the LoRA adapter switched off.
add_library(russ_rollout rollout.cpp)
target_include_directories(russ_rollout PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_rollout PUBLIC russ_model russ_datasets russ_agent russ_guidelines russ_reward russ_common)
