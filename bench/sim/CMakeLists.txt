# bench_sim: milliseconds per simulated ultrasound frame (128 lines × 256 samples) and per RGB-D view.
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE russ_sim)
