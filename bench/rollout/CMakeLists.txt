# PPO benchmark: rollout tokens/s (batched KV-cache sampling) and PPO step time of the real train_ppo loop at the
# default model size; results in docs/performance.md ("PPO").
if(NOT TARGET russ_trainer)  # RUSS_WITH_TORCH=OFF
  return()
endif()
add_executable(bench_ppo bench_ppo.cpp)
target_link_libraries(bench_ppo PRIVATE russ_trainer)
set_target_properties(bench_ppo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
