# The russ binary: one executable, one thin file per subcommand group (cmd_*.cpp) over the module libraries.
add_executable(russ
  main.cpp
  cmd_guidelines.cpp
  cmd_tools.cpp
  cmd_reward.cpp
  cmd_demo.cpp
)
target_link_libraries(russ PRIVATE russ_common russ_reward russ_guidelines CLI11::CLI11)
set_target_properties(russ PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
