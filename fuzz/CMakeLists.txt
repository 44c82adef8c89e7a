# Fuzz harnesses (issue 22): the protocol parser, the dense reward, the JSON/YAML document reader, the HTTP
# chat-completions handler, and the model file formats (safetensors header, GGUF, tokenizer.json); seed corpora (and every crash input found) in fuzz/corpus/<name>/. Each harness aborts
# on what the contracts forbid (an exception escaping a never-throwing parser, anything but russ::Error from a
# reader, a 500 from the server), so a finding is a crash.
#   -DRUSS_FUZZ=ON (clang): fuzz_<name>, libFuzzer executables; scripts/fuzz.sh builds and runs them.
#   otherwise: replay_<name> (replay_main.cpp) and a CTest per harness replaying its corpus once.
set(RUSS_FUZZ_HARNESSES protocol reward document http safetensors gguf tokenizer_json)
foreach(name ${RUSS_FUZZ_HARNESSES})
  if(RUSS_FUZZ)
    set(target fuzz_${name})
    add_executable(${target} ${name}_fuzz.cpp)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    set(target replay_${name})
    add_executable(${target} ${name}_fuzz.cpp replay_main.cpp)
    add_test(NAME fuzz_replay_${name} COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS fuzz)
  endif()
  target_compile_definitions(${target} PRIVATE RUSS_FUZZ_HANDBOOK="${RUSS_DEFAULT_HANDBOOK}")
  if(name STREQUAL "document")
    target_link_libraries(${target} PRIVATE russ_common)
  elseif(name STREQUAL "http")
    target_link_libraries(${target} PRIVATE russ_deploy_core)
  elseif(name MATCHES "^(safetensors|gguf|tokenizer_json)$")
    target_link_libraries(${target} PRIVATE russ_model_formats)
  else()
    target_link_libraries(${target} PRIVATE russ_reward)
  endif()
endforeach()
