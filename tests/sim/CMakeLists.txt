# Simulator tests: patient generation, ultrasound physics (shadows, air gap, determinism), RGB-D capture.
russ_add_test(sim SOURCES sim_test.cpp LIBS russ_sim)
