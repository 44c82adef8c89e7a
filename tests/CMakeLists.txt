# Test suites: one executable per module under tests/<module>/, registered with CTest and labelled by module.
include(GoogleTest)

# russ_add_test(<module> SOURCES a.cpp b.cpp LIBS russ_x ...)
function(russ_add_test module)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  set(name test_${module})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RUSS_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
                                             RUSS_BINARY="${PROJECT_BINARY_DIR}/russ")
  gtest_discover_tests(${name} PROPERTIES LABELS ${module} DISCOVERY_TIMEOUT 60)
endfunction()

foreach(module common reward guidelines sim agent model datasets rollout trainer eval runtime pipeline app)
  if(NOT RUSS_WITH_TORCH AND module IN_LIST RUSS_TORCH_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
