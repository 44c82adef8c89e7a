# russ_model_formats (torch-free): model configs, the byte-level BPE tokenizer (tokenizer.json, GGUF metadata),
# the safetensors header and the GGUF reader / writer — the file formats, built without libtorch too (fuzz/).
# russ_model: tokenizer front (SentencePiece or BPE), Qwen3/Llama transformer with LoRA, HF/PEFT checkpoints,
# KV-cache generation with tool-call constrained decoding. The first module that links libtorch.
find_package(PkgConfig REQUIRED)
# Byte-level BPE: PCRE2 for the pre-tokenizer regexes (\p{L}, \p{N}, lookahead), ICU for NFC and character classes.
pkg_check_modules(PCRE2 REQUIRED IMPORTED_TARGET libpcre2-8)
pkg_check_modules(ICU REQUIRED IMPORTED_TARGET icu-uc)
add_library(russ_model_formats
  model_config.cpp
  bpe_tokenizer.cpp
  bpe_tokenizer_load.cpp
  safetensors.cpp
  gguf.cpp
)
target_include_directories(russ_model_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_model_formats PUBLIC russ_common PRIVATE PkgConfig::PCRE2 PkgConfig::ICU)
# Dequantisation must round exactly as ggml's reference and gguf-py's numpy code: no fused multiply-adds.
set_source_files_properties(gguf.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
if(NOT RUSS_WITH_TORCH)
  return()
endif()

find_package(Torch REQUIRED PATHS /usr/lib/x86_64-linux-gnu/cmake/Torch)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)
# Torch's imported targets are directory-scoped; make them visible to the modules, tests and app that link us.
get_property(russ_torch_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(t ${russ_torch_targets})
  set_target_properties(${t} PROPERTIES IMPORTED_GLOBAL TRUE)
endforeach()

# SentencePiece lives in its own dlopen()ed module: its bundled protobuf must not meet libtorch's (spm_backend.h).
add_library(russ_spm MODULE spm_backend.cpp)
target_include_directories(russ_spm PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_spm PRIVATE PkgConfig::SENTENCEPIECE)
set_target_properties(russ_spm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR} PREFIX "lib")

add_library(russ_model
  tokenizer.cpp
  gguf_model.cpp
  tool_constraint.cpp
  transformer.cpp
  checkpoint.cpp
  generate.cpp
  runtime.cpp
)
target_include_directories(russ_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_model PUBLIC russ_model_formats russ_common ${TORCH_LIBRARIES} PRIVATE ${CMAKE_DL_LIBS})
target_compile_definitions(russ_model PRIVATE RUSS_SPM_MODULE_PATH="$<TARGET_FILE:russ_spm>")
add_dependencies(russ_model russ_spm)
