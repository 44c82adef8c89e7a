# Trainer tests: episode packing, config strictness, the LR schedule, learning, and exact resume.
if(NOT TARGET russ_trainer)  # RUSS_WITH_TORCH=OFF
  return()
endif()
russ_add_test(trainer SOURCES sft_test.cpp LIBS russ_trainer)
