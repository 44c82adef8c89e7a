# russ_guidelines: the scanning handbook — guideline files with machine-checkable annotations, their
# validator (file:line for every error), the condition language of the annotations, and BM25 retrieval.
add_library(russ_guidelines
  condition.cpp
  guideline.cpp
  handbook.cpp
  overlap.cpp
  retrieval.cpp
  workflow.cpp
)
target_link_libraries(russ_guidelines PUBLIC russ_common russ_reward)
