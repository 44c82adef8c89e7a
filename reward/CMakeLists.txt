# russ_reward: tool catalog (OpenAI function schemas + scoring metadata), argument validation, the
# <think>/<tool> output protocol (one renderer, one parser) and the paper's dense argument reward. Torch-free.
add_library(russ_reward
  tool_call.cpp
  schema.cpp
  catalog.cpp
  protocol.cpp
  dense_reward.cpp
)
target_link_libraries(russ_reward PUBLIC russ_common)
