# Model-core benchmarks: LoRA training throughput, decode throughput, KV-cache speed-up, peak memory, BPE encoding.
if(NOT TARGET russ_model)  # RUSS_WITH_TORCH=OFF
  return()
endif()
add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE russ_model)
set_target_properties(bench_model PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# Byte-level BPE encoding throughput (one thread), compared with Hugging Face tokenizers in docs/performance.md.
add_executable(bench_bpe_tokenizer bench_bpe_tokenizer.cpp)
target_link_libraries(bench_bpe_tokenizer PRIVATE russ_model)
target_compile_definitions(bench_bpe_tokenizer PRIVATE RUSS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_bpe_tokenizer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
