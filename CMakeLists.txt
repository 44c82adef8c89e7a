# russ — guideline-driven robotic ultrasound agent: build of every module library, the russ binary and the tests.
cmake_minimum_required(VERSION 3.22)
project(russ VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RUSS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(RUSS_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(RUSS_WITH_TORCH "Build the libtorch modules (model and above); OFF builds the torch-free core only" ON)
option(RUSS_WITH_ROS "Build the ROS 1 robot backend when Debian's roscpp and message packages are found" ON)
option(RUSS_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang; every library instrumented, ASan + UBSan)" OFF)
# model/ builds its torch-free file-format library (russ_model_formats) either way and stops there without torch.
set(RUSS_TORCH_MODULES rollout trainer pipeline)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
if(RUSS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RUSS_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# Where the handbook (guidelines + tool catalog) lives when no --handbook / RUSS_HANDBOOK is given.
set(RUSS_DEFAULT_HANDBOOK "${CMAKE_CURRENT_SOURCE_DIR}/guidelines/handbook")

find_package(nlohmann_json 3.10 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)

# One library per module, in dependency order (lower never includes higher; see docs/architecture.md).
# Torch-free core first; model/ and above link libtorch (found in model/CMakeLists.txt).
foreach(module common reward guidelines sim agent model datasets rollout trainer eval runtime pipeline)
  if(NOT RUSS_WITH_TORCH AND module IN_LIST RUSS_TORCH_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(app)

if(RUSS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(RUSS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(RUSS_FUZZ OR RUSS_BUILD_TESTS)
  add_subdirectory(fuzz)  # libFuzzer harnesses, or (tests) their corpus replays
endif()
