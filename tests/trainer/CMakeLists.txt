# Trainer tests: episode packing, config strictness, the LR schedule, learning, exact resume, and data parallel
# (trainer_dp_worker is one rank of a multi-process run; the test starts two).
if(NOT TARGET russ_trainer)  # RUSS_WITH_TORCH=OFF
  return()
endif()
add_executable(trainer_dp_worker dp_worker.cpp)
target_link_libraries(trainer_dp_worker PRIVATE russ_trainer)
russ_add_test(trainer SOURCES sft_test.cpp LIBS russ_trainer)
add_dependencies(test_trainer trainer_dp_worker)
target_compile_definitions(test_trainer PRIVATE RUSS_DP_WORKER="$<TARGET_FILE:trainer_dp_worker>")
