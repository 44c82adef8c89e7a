# The russ binary: one executable, one thin file per subcommand group (cmd_*.cpp) over the module libraries.
add_executable(russ
  main.cpp
  cmd_guidelines.cpp
  cmd_tools.cpp
  cmd_reward.cpp
  cmd_demo.cpp
  cmd_sim.cpp
  cmd_dataset.cpp
  cmd_export.cpp
)
target_link_libraries(russ PRIVATE russ_common russ_reward russ_guidelines russ_sim russ_agent russ_datasets russ_deploy_core CLI11::CLI11)
if(TARGET russ_model)
  target_sources(russ PRIVATE cmd_model.cpp)
  target_link_libraries(russ PRIVATE russ_model)
  target_compile_definitions(russ PRIVATE RUSS_WITH_MODEL=1)
endif()
set_target_properties(russ PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
if(TARGET russ_trainer)
  target_sources(russ PRIVATE cmd_train.cpp cmd_eval.cpp)
  target_link_libraries(russ PRIVATE russ_trainer russ_eval)
  target_compile_definitions(russ PRIVATE RUSS_WITH_TRAINER=1)
endif()
if(TARGET russ_pipeline)
  target_sources(russ PRIVATE cmd_pipeline.cpp)
  target_link_libraries(russ PRIVATE russ_pipeline)
  target_compile_definitions(russ PRIVATE RUSS_WITH_PIPELINE=1)
endif()
if(TARGET russ_deploy)
  target_sources(russ PRIVATE cmd_run.cpp cmd_serve.cpp)
  target_link_libraries(russ PRIVATE russ_deploy)
  target_compile_definitions(russ PRIVATE RUSS_WITH_DEPLOY=1)
endif()
