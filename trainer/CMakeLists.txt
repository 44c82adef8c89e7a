# russ_trainer: the SFT loop (LoRA or full training) over packed trace episodes — typed config, AdamW with
# warmup + cosine, accumulation, clipping, validation, metrics JSONL, atomic checkpoints with exact resume; data
# parallel over c10d Gloo (distributed.cpp); the PPO loop (fresh LoRA + value head over rollout/ experience, GAE,
# clipped losses, adaptive KL; ppo.cpp).
add_library(russ_trainer
  sft_config.cpp
  packing.cpp
  sft.cpp
  base.cpp
  distributed.cpp
  run_files.cpp
  ppo_config.cpp
  ppo.cpp
)
target_include_directories(russ_trainer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(russ_trainer PUBLIC russ_rollout russ_model russ_datasets russ_guidelines russ_common)
