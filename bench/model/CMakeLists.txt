# Model-core benchmarks: LoRA training throughput, decode throughput, KV-cache speed-up, peak memory.
if(NOT TARGET russ_model)  # RUSS_WITH_TORCH=OFF
  return()
endif()
add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE russ_model)
set_target_properties(bench_model PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
