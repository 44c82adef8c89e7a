// SftConfig reading (strict) and writing (resolved), see sft_config.h.
#include "trainer/sft_config.h"

#include <filesystem>

namespace russ::trainer {

void read_lora_config(ConfigReader& r, model::LoraConfig& c) {
  r.optional("r", c.r);
  r.optional("alpha", c.alpha);
  r.optional("dropout", c.dropout);
  r.optional("target_modules", c.target_modules);
  r.optional("use_rslora", c.use_rslora);
  if (c.r <= 0) r.error("r", "LoRA rank must be positive");
  if (c.r > 65536) r.error("r", "LoRA rank must be at most 65536");
  if (!(c.alpha > 0)) r.error("alpha", "LoRA alpha must be positive");
  if (!(c.dropout >= 0 && c.dropout < 1)) r.error("dropout", "LoRA dropout must be in [0, 1)");
  if (c.target_modules.empty()) r.error("target_modules", "target_modules must name at least one module");
}

void check_optimizer_config(const ConfigReader& r, double weight_decay, double beta1, double beta2, double eps, double grad_clip) {
  if (!(weight_decay >= 0)) r.error("weight_decay", "weight_decay must be >= 0");
  if (!(beta1 >= 0 && beta1 < 1)) r.error("beta1", "beta1 must be in [0, 1)");
  if (!(beta2 >= 0 && beta2 < 1)) r.error("beta2", "beta2 must be in [0, 1)");
  if (!(eps > 0)) r.error("eps", "eps must be positive");
  if (!(grad_clip >= 0)) r.error("grad_clip", "grad_clip must be >= 0 (0 = off)");
}

void read_chat_template_config(ConfigReader& r, ChatTemplateConfig& c) { russ::read_config(r, c); }

nlohmann::json lora_to_json(const model::LoraConfig& c) {
  return {{"r", c.r}, {"alpha", c.alpha}, {"dropout", c.dropout}, {"target_modules", c.target_modules}, {"use_rslora", c.use_rslora}};
}

nlohmann::json chat_template_to_json(const ChatTemplateConfig& c) { return russ::to_json(c); }

std::string absolute_path(const std::string& p) {
  if (p.empty()) return p;
  return std::filesystem::absolute(p).lexically_normal().string();
}

void read_config(ConfigReader& r, SftConfig& c) {
  r.accept("_comment");
  r.optional("base_model", c.base_model);
  r.optional("init_config", c.init_config);
  r.optional("tokenizer", c.tokenizer);
  r.optional("use_lora", c.use_lora);
  if (r.has("lora")) {
    ConfigReader sub = r.child("lora");
    r.accept("lora");
    read_lora_config(sub, c.lora);
    sub.finish();
  }
  r.required("train_data", c.train_data);
  r.optional("val_data", c.val_data);
  if (r.has("chat_template")) {
    ConfigReader sub = r.child("chat_template");
    r.accept("chat_template");
    read_chat_template_config(sub, c.chat_template);
    sub.finish();
  }
  r.optional("max_seq_len", c.max_seq_len);
  r.optional("val_max_episodes", c.val_max_episodes);
  r.optional("max_steps", c.max_steps);
  r.optional("batch_episodes", c.batch_episodes);
  r.optional("grad_accum", c.grad_accum);
  r.optional("lr", c.lr);
  r.optional("min_lr_ratio", c.min_lr_ratio);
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
  r.optional("eval_every", c.eval_every);
  r.optional("checkpoint_every", c.checkpoint_every);
  r.optional("keep_checkpoints", c.keep_checkpoints);

  if (c.base_model.empty() == c.init_config.empty())
    r.error("base_model", "give exactly one of base_model (a model directory) and init_config (a config.json)");
  if (!c.init_config.empty() && c.tokenizer.empty())
    r.error("tokenizer", "init_config needs a tokenizer (a tokenizer.model file)");
  if (c.max_steps <= 0) r.error("max_steps", "max_steps must be positive");
  if (c.batch_episodes <= 0) r.error("batch_episodes", "batch_episodes must be positive");
  if (c.grad_accum <= 0) r.error("grad_accum", "grad_accum must be positive");
  if (c.max_seq_len < 16) r.error("max_seq_len", "max_seq_len must be at least 16");
  if (!(c.lr > 0)) r.error("lr", "lr must be positive");
  if (c.warmup_steps < 0) r.error("warmup_steps", "warmup_steps must be >= 0");
  if (c.log_every <= 0) r.error("log_every", "log_every must be positive");
  if (c.keep_checkpoints <= 0) r.error("keep_checkpoints", "keep at least one checkpoint");
  if (c.max_seq_len > (1 << 20)) r.error("max_seq_len", "max_seq_len must be at most 1048576");
  if (c.val_max_episodes < 0) r.error("val_max_episodes", "val_max_episodes must be >= 0");
  if (c.eval_every < 0) r.error("eval_every", "eval_every must be >= 0 (0 = off)");
  if (c.checkpoint_every < 0) r.error("checkpoint_every", "checkpoint_every must be >= 0 (0 = off)");
  if (!(c.min_lr_ratio >= 0 && c.min_lr_ratio <= 1)) r.error("min_lr_ratio", "min_lr_ratio must be in [0, 1]");
  if (seed < 0) r.error("seed", "seed must be >= 0");
  check_optimizer_config(r, c.weight_decay, c.beta1, c.beta2, c.eps, c.grad_clip);
}

nlohmann::json to_json(const SftConfig& c) {
  return {{"base_model", c.base_model},
          {"init_config", c.init_config},
          {"tokenizer", c.tokenizer},
          {"use_lora", c.use_lora},
          {"lora", lora_to_json(c.lora)},
          {"train_data", c.train_data},
          {"val_data", c.val_data},
          {"chat_template", chat_template_to_json(c.chat_template)},
          {"max_seq_len", c.max_seq_len},
          {"val_max_episodes", c.val_max_episodes},
          {"max_steps", c.max_steps},
          {"batch_episodes", c.batch_episodes},
          {"grad_accum", c.grad_accum},
          {"lr", c.lr},
          {"min_lr_ratio", c.min_lr_ratio},
          {"warmup_steps", c.warmup_steps},
          {"weight_decay", c.weight_decay},
          {"beta1", c.beta1},
          {"beta2", c.beta2},
          {"eps", c.eps},
          {"grad_clip", c.grad_clip},
          {"bf16_autocast", c.bf16_autocast},
          {"seed", static_cast<int64_t>(c.seed)},
          {"log_every", c.log_every},
          {"eval_every", c.eval_every},
          {"checkpoint_every", c.checkpoint_every},
          {"keep_checkpoints", c.keep_checkpoints}};
}

SftConfig load_sft_config(const std::string& path) {
  SftConfig c = load_config<SftConfig>(path);
  for (std::string* p : {&c.base_model, &c.init_config, &c.tokenizer, &c.train_data, &c.val_data}) *p = absolute_path(*p);
  return c;
}

}  // namespace russ::trainer
