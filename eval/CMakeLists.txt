# russ_eval_core: the paper's metrics (step-wise accuracy, success rate, validity) with Wilson intervals,
# breakdowns, confusion matrix, latency quantiles, JSON/CSV/markdown reports and PNG plots. Torch-free.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(russ_eval_core
  metrics.cpp
  plots.cpp
)
target_link_libraries(russ_eval_core PUBLIC russ_common russ_reward PRIVATE ${OpenCV_LIBS})
target_include_directories(russ_eval_core PRIVATE ${OpenCV_INCLUDE_DIRS})
