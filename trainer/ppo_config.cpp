// PpoConfig reading (strict) and writing (resolved), see ppo_config.h.
#include "trainer/ppo_config.h"

#include "trainer/sft_config.h"

namespace russ::trainer {

void read_config(ConfigReader& r, PpoConfig& c) {
  r.accept("_comment");
  r.required("policy_model", c.policy_model);
  if (r.has("lora")) {
    ConfigReader sub = r.child("lora");
    r.accept("lora");
    read_lora_config(sub, c.lora);
    sub.finish();
  }
  if (c.lora.dropout != 0.0) r.error("lora", "PPO needs lora.dropout 0: rollout and training log-probabilities must agree");
  r.one_of("mode", c.mode, {"step", "episode"});
  r.optional("train_data", c.train_data);
  r.optional("val_data", c.val_data);
  r.optional("handbook", c.handbook);
  r.optional("guidelines", c.guidelines);
  r.optional("max_episode_steps", c.max_episode_steps);
  r.optional("episodes_per_step", c.episodes_per_step);
  if (r.has("chat_template")) {
    ConfigReader sub = r.child("chat_template");
    r.accept("chat_template");
    read_chat_template_config(sub, c.chat_template);
    sub.finish();
  }
  r.optional("max_prompt_tokens", c.max_prompt_tokens);
  r.optional("batch_size", c.batch_size);
  r.optional("samples_per_context", c.samples_per_context);
  r.optional("skip_uniform_groups", c.skip_uniform_groups);
  r.optional("max_sampling_rounds", c.max_sampling_rounds);
  r.optional("generation_batch", c.generation_batch);
  r.optional("max_new_tokens", c.max_new_tokens);
  r.optional("temperature", c.temperature);
  r.optional("top_k", c.top_k);
  r.optional("top_p", c.top_p);
  r.optional("constrained", c.constrained);
  r.optional("constrained_logprobs", c.constrained_logprobs);
  r.optional("max_think_chars", c.max_think_chars);
  r.optional("sorted_keys", c.sorted_keys);
  r.optional("context_enums", c.context_enums);
  r.optional("one_step_values", c.one_step_values);
  r.optional("missing_eos_penalty", c.missing_eos_penalty);
  r.optional("num_ppo_epochs", c.num_ppo_epochs);
  r.optional("num_mini_batches", c.num_mini_batches);
  r.optional("micro_batch", c.micro_batch);
  r.optional("gamma", c.gamma);
  r.optional("lam", c.lam);
  r.optional("cliprange", c.cliprange);
  r.optional("cliprange_value", c.cliprange_value);
  r.optional("vf_coef", c.vf_coef);
  r.optional("value_grad_into_policy", c.value_grad_into_policy);
  r.one_of("loss_aggregation", c.loss_aggregation, {"token_mean", "sequence_mean"});
  r.optional("entropy_coef", c.entropy_coef);
  r.one_of("kl_estimator", c.kl_estimator, {"k1", "k3"});
  r.optional("kl_coef", c.kl_coef);
  r.optional("adaptive_kl", c.adaptive_kl);
  r.optional("kl_target", c.kl_target);
  r.optional("kl_horizon", c.kl_horizon);
  r.optional("whiten_rewards", c.whiten_rewards);
  r.one_of("advantage", c.advantage, {"gae", "group"});
  r.optional("max_steps", c.max_steps);
  r.optional("lr", c.lr);
  r.optional("value_lr", c.value_lr);
  r.one_of("lr_schedule", c.lr_schedule, {"linear", "constant"});
  r.optional("warmup_steps", c.warmup_steps);
  r.optional("weight_decay", c.weight_decay);
  r.optional("beta1", c.beta1);
  r.optional("beta2", c.beta2);
  r.optional("eps", c.eps);
  r.optional("grad_clip", c.grad_clip);
  r.optional("bf16_autocast", c.bf16_autocast);
  int64_t seed = static_cast<int64_t>(c.seed);
  r.optional("seed", seed);
  c.seed = static_cast<uint64_t>(seed);
  r.optional("log_every", c.log_every);
  r.optional("log_update_direction", c.log_update_direction);
  r.optional("eval_every", c.eval_every);
  r.optional("eval_contexts", c.eval_contexts);
  r.optional("checkpoint_every", c.checkpoint_every);
  r.optional("keep_checkpoints", c.keep_checkpoints);
  r.optional("probe_contexts", c.probe_contexts);
  r.optional("probe_samples", c.probe_samples);
  int64_t probe_seed = static_cast<int64_t>(c.probe_seed);
  r.optional("probe_seed", probe_seed);
  c.probe_seed = static_cast<uint64_t>(probe_seed);

  if (c.mode == "step" && c.train_data.empty()) r.error("train_data", "step mode needs train_data (a trace JSONL file)");
  if (c.mode == "episode" && c.episodes_per_step <= 0) r.error("episodes_per_step", "episodes_per_step must be positive");
  if (c.max_episode_steps <= 0) r.error("max_episode_steps", "max_episode_steps must be positive");
  if (c.max_prompt_tokens < 0) r.error("max_prompt_tokens", "max_prompt_tokens must be >= 0 (0 = no limit)");
  if (c.batch_size < 2) r.error("batch_size", "batch_size must be at least 2 (advantage whitening needs a variance)");
  if (c.samples_per_context <= 0 || c.batch_size % c.samples_per_context != 0)
    r.error("samples_per_context", "samples_per_context must be positive and divide batch_size");
  if (c.mode == "episode" && c.samples_per_context != 1)
    r.error("samples_per_context", "episode mode samples one response per state (samples_per_context 1)");
  if (c.skip_uniform_groups && c.samples_per_context < 2)
    r.error("skip_uniform_groups", "skip_uniform_groups needs samples_per_context >= 2 (a group of one is always uniform)");
  if (c.max_sampling_rounds <= 0) r.error("max_sampling_rounds", "max_sampling_rounds must be positive");
  if (c.advantage == "group" && c.samples_per_context < 2)
    r.error("advantage", "the group advantage needs samples_per_context >= 2 (a leave-one-out baseline)");
  if (c.generation_batch <= 0) r.error("generation_batch", "generation_batch must be positive");
  if (c.max_new_tokens <= 0) r.error("max_new_tokens", "max_new_tokens must be positive");
  if (!(c.temperature > 0)) r.error("temperature", "PPO samples: temperature must be > 0");
  if (c.top_k < 0) r.error("top_k", "top_k must be >= 0");
  if (!(c.top_p > 0 && c.top_p <= 1)) r.error("top_p", "top_p must be in (0, 1]");
  if (c.max_think_chars < 0) r.error("max_think_chars", "max_think_chars must be >= 0");
  if (c.missing_eos_penalty < 0) r.error("missing_eos_penalty", "missing_eos_penalty must be >= 0 (0 = off)");
  if (c.num_ppo_epochs <= 0) r.error("num_ppo_epochs", "num_ppo_epochs must be positive");
  if (c.num_mini_batches <= 0 || c.num_mini_batches > c.batch_size)
    r.error("num_mini_batches", "num_mini_batches must be in [1, batch_size]");
  if (c.micro_batch <= 0) r.error("micro_batch", "micro_batch must be positive");
  if (!(c.gamma >= 0 && c.gamma <= 1)) r.error("gamma", "gamma must be in [0, 1]");
  if (!(c.lam >= 0 && c.lam <= 1)) r.error("lam", "lam must be in [0, 1]");
  if (!(c.cliprange > 0)) r.error("cliprange", "cliprange must be positive");
  if (!(c.cliprange_value > 0)) r.error("cliprange_value", "cliprange_value must be positive");
  if (c.vf_coef < 0) r.error("vf_coef", "vf_coef must be >= 0");
  if (c.kl_coef < 0) r.error("kl_coef", "kl_coef must be >= 0");
  if (c.adaptive_kl && !(c.kl_target > 0)) r.error("kl_target", "the adaptive KL controller needs kl_target > 0");
  if (c.adaptive_kl && !(c.kl_horizon > 0)) r.error("kl_horizon", "the adaptive KL controller needs kl_horizon > 0");
  if (c.max_steps <= 0) r.error("max_steps", "max_steps must be positive");
  if (!(c.lr > 0)) r.error("lr", "lr must be positive");
  if (!(c.value_lr > 0)) r.error("value_lr", "value_lr must be positive");
  if (c.warmup_steps < 0) r.error("warmup_steps", "warmup_steps must be >= 0");
  if (c.log_every <= 0) r.error("log_every", "log_every must be positive");
  if (c.eval_every < 0) r.error("eval_every", "eval_every must be >= 0");
  if (c.eval_contexts <= 0) r.error("eval_contexts", "eval_contexts must be positive");
  if (c.checkpoint_every < 0) r.error("checkpoint_every", "checkpoint_every must be >= 0");
  if (c.keep_checkpoints <= 0) r.error("keep_checkpoints", "keep at least one checkpoint");
  if (c.probe_contexts < 0) r.error("probe_contexts", "probe_contexts must be >= 0 (0 = off)");
  if (c.probe_contexts > 0 && c.mode != "step") r.error("probe_contexts", "the reward probe samples trace contexts (step mode)");
  if (c.probe_samples <= 0) r.error("probe_samples", "probe_samples must be positive");
  if (seed < 0) r.error("seed", "seed must be >= 0");
  if (c.entropy_coef < 0) r.error("entropy_coef", "entropy_coef must be >= 0");
  check_optimizer_config(r, c.weight_decay, c.beta1, c.beta2, c.eps, c.grad_clip);
}

nlohmann::json to_json(const PpoConfig& c) {
  return {{"policy_model", c.policy_model},
          {"lora", lora_to_json(c.lora)},
          {"mode", c.mode},
          {"train_data", c.train_data},
          {"val_data", c.val_data},
          {"handbook", c.handbook},
          {"guidelines", c.guidelines},
          {"max_episode_steps", c.max_episode_steps},
          {"episodes_per_step", c.episodes_per_step},
          {"chat_template", chat_template_to_json(c.chat_template)},
          {"max_prompt_tokens", c.max_prompt_tokens},
          {"batch_size", c.batch_size},
          {"samples_per_context", c.samples_per_context},
          {"skip_uniform_groups", c.skip_uniform_groups},
          {"max_sampling_rounds", c.max_sampling_rounds},
          {"generation_batch", c.generation_batch},
          {"max_new_tokens", c.max_new_tokens},
          {"temperature", c.temperature},
          {"top_k", c.top_k},
          {"top_p", c.top_p},
          {"constrained", c.constrained},
          {"constrained_logprobs", c.constrained_logprobs},
          {"max_think_chars", c.max_think_chars},
          {"sorted_keys", c.sorted_keys},
          {"context_enums", c.context_enums},
          {"one_step_values", c.one_step_values},
          {"missing_eos_penalty", c.missing_eos_penalty},
          {"num_ppo_epochs", c.num_ppo_epochs},
          {"num_mini_batches", c.num_mini_batches},
          {"micro_batch", c.micro_batch},
          {"gamma", c.gamma},
          {"lam", c.lam},
          {"cliprange", c.cliprange},
          {"cliprange_value", c.cliprange_value},
          {"vf_coef", c.vf_coef},
          {"value_grad_into_policy", c.value_grad_into_policy},
          {"loss_aggregation", c.loss_aggregation},
          {"entropy_coef", c.entropy_coef},
          {"kl_estimator", c.kl_estimator},
          {"kl_coef", c.kl_coef},
          {"adaptive_kl", c.adaptive_kl},
          {"kl_target", c.kl_target},
          {"kl_horizon", c.kl_horizon},
          {"whiten_rewards", c.whiten_rewards},
          {"advantage", c.advantage},
          {"max_steps", c.max_steps},
          {"lr", c.lr},
          {"value_lr", c.value_lr},
          {"lr_schedule", c.lr_schedule},
          {"warmup_steps", c.warmup_steps},
          {"weight_decay", c.weight_decay},
          {"beta1", c.beta1},
          {"beta2", c.beta2},
          {"eps", c.eps},
          {"grad_clip", c.grad_clip},
          {"bf16_autocast", c.bf16_autocast},
          {"seed", static_cast<int64_t>(c.seed)},
          {"log_every", c.log_every},
          {"log_update_direction", c.log_update_direction},
          {"eval_every", c.eval_every},
          {"eval_contexts", c.eval_contexts},
          {"checkpoint_every", c.checkpoint_every},
          {"keep_checkpoints", c.keep_checkpoints},
          {"probe_contexts", c.probe_contexts},
          {"probe_samples", c.probe_samples},
          {"probe_seed", static_cast<int64_t>(c.probe_seed)}};
}

PpoConfig load_ppo_config(const std::string& path) {
  PpoConfig c = load_config<PpoConfig>(path);
  for (std::string* p : {&c.policy_model, &c.train_data, &c.val_data, &c.handbook}) *p = absolute_path(*p);
  return c;
}

}  // namespace russ::trainer
