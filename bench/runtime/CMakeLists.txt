# bench_runtime: milliseconds per confidence map (128 × 256) and per expert episode without image writes.
add_executable(bench_runtime bench_runtime.cpp)
target_link_libraries(bench_runtime PRIVATE russ_runtime)
