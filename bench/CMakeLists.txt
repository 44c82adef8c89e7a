# Benchmarks: one executable per concern; results and the commands that produced them go to docs/performance.md.
foreach(module sim agent runtime model trainer rollout)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
