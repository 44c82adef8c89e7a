// PpoConfig — every knob of one PPO run (the paper's RL stage), read strictly from JSON (unknown keys rejected
// with file:line, contradictions rejected) and written back resolved into the run directory and every
// checkpoint. Defaults follow TRL's PPOConfig (trl/experimental/ppo, see ../shared/research/ppo_anchors.md §1.2)
// except where LoRA or this task says otherwise (each such default says why).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "datasets/chat_template.h"
#include "model/tool_constraint.h"
#include "model/transformer.h"

namespace russ::trainer {

struct PpoConfig {
  // Model: the SFT model merged into the base (an HF directory with tokenizer.model, e.g. RUN/sft/model); a
  // fresh LoRA on every linear layer; the reference policy is the same network with the adapter off.
  std::string policy_model;
  model::LoraConfig lora = {8, 16.0, 0.0, {"q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"}, false};

  // Data / environment.
  std::string mode = "step";        // "step": trace contexts, one response each (the paper); "episode": closed loop
  std::string train_data;           // step mode: trace JSONL (RUN/dataset/train.jsonl)
  std::string val_data;             // optional trace JSONL: eval/scores of greedy responses every eval_every steps
  std::string handbook;             // "" = the handbook the russ binary uses (tools.json scores; episode mode guidelines)
  std::vector<std::string> guidelines;  // episode mode: guideline ids; empty = the handbook's train split
  int max_episode_steps = 40;       // episode mode
  int episodes_per_step = 2;        // episode mode: simulated examinations per PPO step (batch_size is then a cap)
  ChatTemplateConfig chat_template;
  int max_prompt_tokens = 4096;     // longer contexts are left out (0 = no limit)

  // Rollout (TRL: temperature 0.7, top_k 0, top_p 1; response_length 53 is too short for a tool call).
  int batch_size = 16;              // responses per PPO step
  // Groups (GRPO / RLOO sampling, ppo_anchors.md §1.8, §2.1): each step draws batch_size / samples_per_context
  // contexts and samples each samples_per_context times (batch_size must be a multiple). 1 = one response each.
  int samples_per_context = 1;
  // samples_per_context > 1: a group whose responses all score the same carries no information about which
  // response is better (TRL logs its share as frac_reward_zero_std); such groups are left out of the update and
  // more contexts are drawn, up to max_sampling_rounds rollouts per step (DAPO's dynamic sampling). When every
  // group of every round is uniform the last round is trained on as it is.
  bool skip_uniform_groups = false;
  int max_sampling_rounds = 1;
  int generation_batch = 8;         // prompts per generate() call
  int max_new_tokens = 160;
  double temperature = 0.7;
  int top_k = 0;
  double top_p = 1.0;
  bool constrained = true;
  // Constrained decoding: PPO's log-probabilities (old, new, reference; hence ratio, KL, entropy) are those of the
  // grammar-masked distribution the sampler draws from, and the policy loss averages over the tokens where the
  // grammar left a choice (forced tokens have log-probability 0 and no gradient). false: over the whole vocabulary
  // (TRL's form), which trains a distribution that is not the one sampled. Exact with top_k 0 and top_p 1.
  bool constrained_logprobs = true;
  int max_think_chars = 400;
  // Constrained decoding as evaluation decodes (ModelPolicyOptions; the pipeline copies its eval settings here):
  // keys in sorted order, these arguments grounded in each context's guideline, one step's values together.
  bool sorted_keys = true;
  std::vector<std::string> context_enums = model::default_context_keys();
  bool one_step_values = true;
  double missing_eos_penalty = 0.0; // > 0: subtracted from the score of responses without end-of-turn (TRL)

  // PPO (TRL defaults).
  int num_ppo_epochs = 4;
  int num_mini_batches = 1;
  int micro_batch = 4;              // sequences per forward/backward inside a minibatch (memory, not maths)
  double gamma = 1.0;
  double lam = 0.95;
  double cliprange = 0.2;
  double cliprange_value = 0.2;
  double vf_coef = 0.1;
  // true (default, the behaviour of sessions 1-4): the value loss's gradient also flows through the shared hidden
  // states into the policy's LoRA (TRL's legacy AutoModelForCausalLMWithValueHead). false: the head reads them
  // detached, so only the policy loss moves the adapter (a separate critic, as TRL's value model). On the default
  // the detached run lost less sampled training reward (-0.043 vs -0.078, 5 group steps) but did not raise it, so the
  // default stays as it was (docs/notes/issue-7.md, Session 5).
  bool value_grad_into_policy = true;
  // How the policy loss (and entropy bonus) of a minibatch is averaged: "token_mean" (TRL / verl default) over all its
  // chosen tokens, so long responses weigh more; "sequence_mean" over each response's chosen tokens first, then over
  // the responses (verl's seq-mean-token-mean), so every response's advantage counts once.
  std::string loss_aggregation = "token_mean";
  double entropy_coef = 0.0;        // TRL has no entropy bonus; entropy is tracked either way
  std::string kl_estimator = "k1";  // "k1": logp - ref; "k3": (r - 1) - log r with r = ref/p
  double kl_coef = 0.05;            // initial coefficient of the per-token KL penalty in the reward
  bool adaptive_kl = true;          // Ziegler et al. controller (legacy TRL adap_kl_ctrl): target / horizon
  double kl_target = 6.0;
  double kl_horizon = 10000.0;
  bool whiten_rewards = false;
  // "gae": GAE(gamma, lam) over the value head (TRL / verl / OpenRLHF default). "group" (needs samples_per_context
  // > 1): A_t = (return-to-go of the shaped reward from token t) − the leave-one-out mean score of the other
  // responses of the same context (RLOO; OpenRLHF's rloo estimator), then whitened as GAE's. The value head is
  // still trained on the GAE returns (logged, not used), so the run directory keeps its layout.
  std::string advantage = "gae";

  // Optimisation. LoRA wants ~10x the full fine-tuning LR (TRL 3e-6 -> 3e-5; "LoRA Without Regret"); the
  // fresh value head learns at 10x that (critic/actor LR ratio of verl and OpenRLHF).
  int max_steps = 50;
  double lr = 3e-5;
  double value_lr = 3e-4;
  std::string lr_schedule = "linear";  // "linear" decay to 0 over max_steps (TRL's default) | "constant"
  int warmup_steps = 0;
  double weight_decay = 0.0;
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  double grad_clip = 1.0;           // 0 = off
  bool bf16_autocast = true;
  uint64_t seed = 1;

  // Bookkeeping.
  int log_every = 1;
  // Update direction check: after each step's update, one more forward pass over the step's responses logs how the
  // summed log-probability of the tokens the policy chose moved, separately for the responses whose mean advantage
  // was positive and negative (update/dlogp_pos, update/dlogp_neg, update/n_pos, update/n_neg): the first should
  // rise and the second fall. Costs one policy forward pass per step; off by default.
  bool log_update_direction = false;
  int eval_every = 0;               // 0 = only at the start and the end (when val_data is given)
  int eval_contexts = 32;           // validation contexts scored per evaluation
  int checkpoint_every = 10;        // 0 = only at the end
  // Training-reward probe: the mean dense reward of responses sampled at `temperature` on a fixed set of training
  // contexts (probe_contexts of train_data drawn by probe_seed, probe_samples each, sampler seed probe_seed), before
  // the first update and after the last, written to probe-step-NNNNNN.json; the end compares the two paired by
  // context (probe/delta with a 95 % t interval, improved / worsened counts, exact sign-test p). 0 = off.
  int probe_contexts = 0;
  int probe_samples = 2;
  uint64_t probe_seed = 4242;
  int keep_checkpoints = 2;
};

void read_config(ConfigReader& r, PpoConfig& c);
nlohmann::json to_json(const PpoConfig& c);
// Paths relative to the working directory become absolute in the resolved config.
PpoConfig load_ppo_config(const std::string& path);

}  // namespace russ::trainer
