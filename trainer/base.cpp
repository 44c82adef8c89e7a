// The embedded base model's corpus, tokenizer and from-scratch training (see base.h).
#include "trainer/base.h"

#include <filesystem>
#include <random>

#include "common/error.h"
#include "common/files.h"
#include "datasets/leakage.h"
#include "guidelines/handbook.h"
#include "model/tokenizer.h"
#include "trainer/packing.h"

namespace russ::trainer {

void read_config(ConfigReader& r, BaseConfig& c) {
  r.accept("_comment");
  r.section("tasks", c.tasks);
  r.optional("train_episodes", c.train_episodes);
  r.optional("val_episodes", c.val_episodes);
  int64_t seed = static_cast<int64_t>(c.seed);
  r.optional("seed", seed);
  c.seed = static_cast<uint64_t>(seed);
  r.optional("trace_data", c.trace_data);
  r.optional("vocab_size", c.vocab_size);
  r.optional("model_config", c.model_config);
  r.optional("init_model", c.init_model);
  if (c.model_config.empty() == c.init_model.empty())
    r.error("model_config", "give exactly one of model_config (train from scratch) and init_model (continue a base)");
  r.optional("train", c.train);
  if (!c.train.is_object()) r.error("train", "'train' must be an object of SFT loop settings");
  for (const char* k : {"base_model", "init_config", "tokenizer", "train_data", "val_data", "use_lora"})
    if (c.train.contains(k)) r.error("train", std::string("'train' may not set ") + k, "prepare_base fills it in");
  if (c.train_episodes <= 0) r.error("train_episodes", "train_episodes must be positive");
}

SftConfig prepare_base(const BaseConfig& cfg, const std::string& handbook_dir, const std::string& out_dir) {
  namespace fs = std::filesystem;
  make_dirs(out_dir);
  const std::string out = fs::absolute(out_dir).lexically_normal().string();

  // 1. Synthetic corpus: every episode a freshly drawn task.
  SyntheticTaskGenerator gen(cfg.tasks);
  std::mt19937_64 rng(cfg.seed);
  const ChatTemplateConfig tmpl_cfg{"compact", 0};
  std::vector<std::pair<std::string, std::string>> corpus;  // (id, text) for the tokenizer and the leakage check
  std::string train, val;
  for (int i = 0; i < cfg.train_episodes + cfg.val_episodes; ++i) {
    const SyntheticTask task = gen.generate(rng);
    const std::string id = "synthetic/" + std::to_string(i);
    const TraceEpisode ep = gen.run_episode(task, cfg.seed * 1000003 + i, id);
    const ChatTemplate tmpl(tmpl_cfg, task.tools_openai);
    const auto records = episode_records(ep, tmpl);
    for (const auto& r : records) (i < cfg.train_episodes ? train : val) += r.dump() + "\n";
    const TraceExample last = parse_record(records.back(), id);
    corpus.emplace_back(id, tmpl.render_prompt(last.prompt) + tmpl.render_target(last.response));
  }
  write_file_atomic(out + "/synthetic_train.jsonl", train);
  write_file_atomic(out + "/synthetic_val.jsonl", val);

  // 2. Tokenizer on synthetic + training traces, checked against every held-out guideline (a continued base
  //    keeps its own tokenizer; its corpus is still checked).
  if (!cfg.trace_data.empty() && cfg.init_model.empty())
    for (auto& [id, text] : episode_texts(cfg.trace_data, tmpl_cfg)) corpus.emplace_back(id, std::move(text));
  const Handbook hb = Handbook::load(handbook_dir);
  const LeakageReport leak = check_leakage(corpus, hb.split("heldout"));
  write_file_atomic(out + "/tokenizer_leakage.json", leak.to_json().dump(2) + "\n");
  if (!leak.ok())
    fail(Location{cfg.trace_data}, "the tokenizer corpus quotes held-out guideline " + leak.leaks[0].guideline + " (" +
                                       leak.leaks[0].text_id + ": \"" + leak.leaks[0].ngram + "\")",
         "never pass held-out traces as trace_data");
  nlohmann::json j = cfg.train;
  if (cfg.init_model.empty()) {
    std::vector<std::string> docs;
    for (auto& [id, text] : corpus) docs.push_back(text);
    model::TokenizerTrainOptions to;
    to.vocab_size = cfg.vocab_size;
    model::Tokenizer::train(docs, to).save(out + "/tokenizer.model");
    // 3. The loop's config: every weight trainable, from a random initialisation.
    j["init_config"] = fs::absolute(cfg.model_config).lexically_normal().string();
    j["tokenizer"] = out + "/tokenizer.model";
  } else {
    // 3. The loop's config: every weight trainable, from the given base.
    if (!file_exists(cfg.init_model + "/tokenizer.model"))
      fail(Location{cfg.init_model}, "init_model has no tokenizer.model", "give a model directory written by russ train");
    j["base_model"] = fs::absolute(cfg.init_model).lexically_normal().string();
  }
  j["train_data"] = out + "/synthetic_train.jsonl";
  if (cfg.val_episodes > 0) j["val_data"] = out + "/synthetic_val.jsonl";
  j["use_lora"] = false;
  write_file_atomic(out + "/sft.json", j.dump(2) + "\n");
  return load_sft_config(out + "/sft.json");
}

}  // namespace russ::trainer
