# Model-core tests: tokenizer, safetensors, transformer parity / KV cache / LoRA, checkpoints, generation.
if(NOT TARGET russ_model)  # RUSS_WITH_TORCH=OFF
  return()
endif()
russ_add_test(model SOURCES
  test_util.cpp
  tokenizer_test.cpp
  bpe_tokenizer_test.cpp
  safetensors_test.cpp
  transformer_test.cpp
  checkpoint_test.cpp
  generation_test.cpp
  tool_constraint_test.cpp
  cli_test.cpp
  model_config_test.cpp
  gguf_test.cpp
  LIBS russ_model)
add_dependencies(test_model russ)  # cli_test runs the binary
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # gguf_test compares SHA-256 digests of dequantised tensors
target_link_libraries(test_model PRIVATE OpenSSL::Crypto)
