# SFT trainer benchmark: tokens/s and peak RSS of the real train_sft loop at the default model size, in one or
# several (data-parallel) processes.
if(NOT TARGET russ_trainer)  # RUSS_WITH_TORCH=OFF
  return()
endif()
add_executable(bench_sft bench_sft.cpp)
target_link_libraries(bench_sft PRIVATE russ_trainer)
set_target_properties(bench_sft PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
