# russ_datasets: SFT trace datasets — the shared chat template, the teacher LLM client (OpenAI-compatible
# HTTP), teacher judgement, rationales, synthetic tool-use tasks, the trace builder over the simulator, and
# the held-out leakage check. Torch-free.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(russ_datasets
  chat_template.cpp
  openai_client.cpp
  teacher.cpp
  leakage.cpp
  rationale.cpp
  trace.cpp
  synthetic_tasks.cpp
  augment.cpp
  builder.cpp
)
target_link_libraries(russ_datasets PUBLIC russ_common russ_reward russ_guidelines russ_agent PRIVATE PkgConfig::HTTPLIB)
