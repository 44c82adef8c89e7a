# russ_common: errors with locations, strict JSON configs, atomic files, text utilities, progress bars.
add_library(russ_common
  error.cpp
  json_util.cpp
  config.cpp
  files.cpp
  text.cpp
  units.cpp
  progress.cpp
  source_map.cpp
)
target_include_directories(russ_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_common PUBLIC nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
target_compile_definitions(russ_common PUBLIC RUSS_DEFAULT_HANDBOOK="${RUSS_DEFAULT_HANDBOOK}")
