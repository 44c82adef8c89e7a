# bench_agent: milliseconds per confidence map (128 × 256) and per expert episode without image writes.
add_executable(bench_agent bench_agent.cpp)
target_link_libraries(bench_agent PRIVATE russ_agent)
