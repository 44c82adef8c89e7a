# russ_eval_core: the paper's metrics (step-wise accuracy, success rate, validity) with Wilson intervals,
# breakdowns, confusion matrix, latency quantiles, JSON/CSV/markdown reports and PNG plots, and
# EndpointPolicy (a model behind an OpenAI-compatible server). Torch-free.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(russ_eval_core
  metrics.cpp
  plots.cpp
  evaluate.cpp
  copy_probe.cpp
  endpoint_policy.cpp
)
target_link_libraries(russ_eval_core PUBLIC russ_common russ_reward russ_guidelines russ_agent russ_datasets PRIVATE ${OpenCV_LIBS})
target_include_directories(russ_eval_core PRIVATE ${OpenCV_INCLUDE_DIRS})

# russ_eval: the model side of evaluation (ModelPolicy over model/ generation); only with libtorch.
if(TARGET russ_model)
  add_library(russ_eval model_policy.cpp)
  target_include_directories(russ_eval PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(russ_eval PUBLIC russ_eval_core russ_model russ_datasets russ_agent)
endif()
