# Rollout and PPO tests: batch masks, logprob recomputation, the reference with the adapter off, episode-mode
# references, GAE / whitening / reward placement / KL parity with the reference formulas, ratio 1 and KL 0 at the
# first step, learning on an easy task, exact resume, strict configs. One executable (both need the tiny fixture).
if(NOT TARGET russ_trainer)  # RUSS_WITH_TORCH=OFF
  return()
endif()
russ_add_test(rollout SOURCES fixture.cpp rollout_test.cpp ppo_test.cpp LIBS russ_trainer russ_rollout)
target_compile_definitions(test_rollout PRIVATE RUSS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
