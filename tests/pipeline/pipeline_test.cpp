// The one-command pipeline on a tiny world: every stage runs and leaves its outputs, a restart skips finished
// stages and reruns only what is missing, a different config (or a stage config file whose content changed) is
// refused, and bad configs name the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "common/config.h"
#include "common/error.h"
#include "common/files.h"
#include "guidelines/handbook.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "model/tokenizer.h"
#include "model/transformer.h"
#include "pipeline/pipeline.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace russ {
namespace {

std::string temp_dir(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("russ_pipeline_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

// A random tiny base (tokenizer on the training guidelines' text) and tiny stage configs.
struct Tiny {
  std::string dir, base, dataset, sft;
};

const Tiny& tiny() {
  static Tiny t = [] {
    model::configure_runtime();
    Tiny t;
    t.dir = temp_dir("fixture");
    std::vector<std::string> corpus;
    for (const Guideline* g : handbook().split("train")) corpus.push_back(g->render());
    corpus.push_back(handbook().catalog.openai_tools().dump());
    model::TokenizerTrainOptions to;
    to.vocab_size = 600;
    const auto tok = model::Tokenizer::train(corpus, to);
    model::ModelConfig mc;
    mc.vocab_size = tok.vocab_size();
    mc.hidden_size = 32;
    mc.intermediate_size = 64;
    mc.num_hidden_layers = 1;
    mc.num_attention_heads = 2;
    mc.num_key_value_heads = 1;
    mc.head_dim = 16;
    mc.max_position_embeddings = 8192;
    model::CausalLM net(mc);
    net->init_weights(5);
    model::SaveOptions so;
    so.tokenizer = &tok;
    t.base = t.dir + "/base";
    model::save_pretrained(net, t.base, so);
    t.dataset = t.dir + "/dataset.json";
    write_file_atomic(t.dataset, R"({"split": "train", "guidelines": ["kidney_right_flank"], "seeds_per_guideline": 2,
      "val_fraction": 0.5, "coverage_top_up_seeds": 0})");
    t.sft = t.dir + "/sft.json";
    write_file_atomic(t.sft, R"({"base_model": "unused", "train_data": "unused", "lora": {"r": 2, "alpha": 4},
      "max_seq_len": 4096, "max_steps": 2, "grad_accum": 1, "warmup_steps": 1, "eval_every": 0,
      "checkpoint_every": 1, "bf16_autocast": false})");
    return t;
  }();
  return t;
}

PipelineConfig load(const std::string& path) { return load_config<PipelineConfig>(path); }

std::string write_config(const std::string& dir, const std::string& out, int max_steps_per_guideline,
                         const std::string& sft = tiny().sft) {
  const Tiny& t = tiny();
  const json j = {{"out", out},
                  {"dataset", t.dataset},
                  {"base_model", t.base},
                  {"sft", sft},
                  {"eval",
                   {{"step_seeds", 1}, {"max_steps_per_guideline", max_steps_per_guideline}, {"success_seeds", 1},
                    {"max_episode_steps", 2}, {"max_new_tokens", 24}, {"batch_size", 2}, {"workers", 1}, {"expert", true}}}};
  const std::string path = dir + "/pipeline_" + std::to_string(max_steps_per_guideline) + ".json";
  write_file_atomic(path, j.dump(2));
  return path;
}

std::string text_with_more_steps(std::string text) {
  const std::string from = "\"max_steps\": 2";
  const size_t at = text.find(from);
  if (at == std::string::npos) ADD_FAILURE() << "fixture SFT config has no max_steps 2";
  else text.replace(at, from.size(), "\"max_steps\": 3");
  return text;
}

TEST(Pipeline, RunsEveryStageThenARestartRerunsOnlyWhatIsMissing) {
  const std::string dir = temp_dir("run");
  const std::string out = dir + "/run";
  PipelineOptions opt;
  opt.handbook_dir = RUSS_DEFAULT_HANDBOOK;
  const std::string sft_cfg = dir + "/sft.json";  // a copy this test edits
  const std::string sft_text = read_file(tiny().sft);
  write_file_atomic(sft_cfg, sft_text);
  const std::string cfg_path = write_config(dir, out, 2, sft_cfg);
  run_pipeline(load(cfg_path), opt);

  for (const char* f : {"config.json", "state.json", "report.md", "dataset/train.jsonl", "base/model/model.safetensors",
                        "sft/adapter/adapter_config.json", "sft/model/model.safetensors", "eval/base/eval.json",
                        "eval/sft/eval.json", "eval/expert/eval.json"})
    EXPECT_TRUE(file_exists(out + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(out + "/ppo")) << "no ppo config, no PPO stage";
  json state = json::parse(read_file(out + "/state.json"));
  for (const char* s : {"dataset", "base", "sft", "eval_base", "eval_sft", "eval_expert"})
    EXPECT_TRUE(state["stages"].contains(s)) << s;
  const json expert = json::parse(read_file(out + "/eval/expert/eval.json"));
  EXPECT_EQ(expert["step_accuracy"].get<double>(), 1.0);
  const std::string report = read_file(out + "/report.md");
  EXPECT_NE(report.find("russ: SFT (LoRA r2)"), std::string::npos) << "the label says how the run trained (fixture: r 2)";
  EXPECT_NE(report.find("paper: Qwen3 base"), std::string::npos);

  // "Kill" after SFT: forget the SFT evaluation; the restart redoes it and touches nothing else.
  const auto sft_time = fs::last_write_time(out + "/sft/model/model.safetensors");
  const auto data_time = fs::last_write_time(out + "/dataset/train.jsonl");
  state["stages"].erase("eval_sft");
  write_file_atomic(out + "/state.json", state.dump(2));
  fs::remove_all(out + "/eval/sft");
  run_pipeline(load(cfg_path), opt);
  EXPECT_TRUE(file_exists(out + "/eval/sft/eval.json"));
  EXPECT_EQ(fs::last_write_time(out + "/sft/model/model.safetensors"), sft_time);
  EXPECT_EQ(fs::last_write_time(out + "/dataset/train.jsonl"), data_time);
  const json resolved = json::parse(read_file(out + "/config.json"));
  EXPECT_EQ(resolved["stage_sha256"]["sft"].get<std::string>().size(), 64u);
  EXPECT_TRUE(resolved["stage_sha256"].contains("dataset"));

  // The same paths with a stage file's content changed are refused, naming the file; restored, the restart is fine.
  write_file_atomic(sft_cfg, text_with_more_steps(sft_text));
  try {
    run_pipeline(load(cfg_path), opt);
    FAIL() << "a changed SFT config file was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sft stage config " + sft_cfg + " changed"), std::string::npos) << e.what();
  }
  write_file_atomic(sft_cfg, sft_text);
  EXPECT_NO_THROW(run_pipeline(load(cfg_path), opt));

  // Another config in the same run directory is refused.
  try {
    run_pipeline(load(write_config(dir, out, 3)), opt);
    FAIL() << "a changed config was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("different pipeline config"), std::string::npos) << e.what();
  }
}

TEST(Pipeline, BadConfigsNameTheField) {
  const std::string dir = temp_dir("bad");
  auto error_of = [&](const std::string& text) {
    write_file_atomic(dir + "/p.json", text);
    try {
      load(dir + "/p.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const Tiny& t = tiny();
  const std::string ok = R"("dataset": ")" + t.dataset + R"(", "sft": ")" + t.sft + R"(")";
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "colour": 1})").find("colour"), std::string::npos);
  EXPECT_NE(error_of("{" + ok + "}").find("exactly one of base_model and base_config"), std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": "/nonexistent/base"})").find("does not exist"), std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "base_continue_config": ")" + t.sft + R"("})")
                .find("continues a base trained from base_config"),
            std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "eval": {"workers": 0}})").find("workers"),
            std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "eval": {"max_episode_steps": -1}})")
                .find("max_episode_steps"),
            std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "eval": {"max_think_chars": -5}})")
                .find("max_think_chars"),
            std::string::npos);
  EXPECT_NE(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "eval": {"context_enums": "organ"}})")
                .find("context_enums"),
            std::string::npos);
  EXPECT_EQ(error_of("{" + ok + R"(, "base_model": ")" + t.base + R"(", "eval": {"max_episode_steps": 0}})"), "accepted")
      << "0 = each guideline's worst case";
  // An argument no tool has is refused before the run directory is written, naming the file and the field.
  write_file_atomic(dir + "/typo.json", "{" + ok + R"(, "base_model": ")" + t.base + R"(", "out": ")" + dir +
                                            R"(/never", "eval": {"context_enums": ["organ", "speed_mms"]}})");
  PipelineOptions opt;
  opt.handbook_dir = RUSS_DEFAULT_HANDBOOK;
  opt.config_file = dir + "/typo.json";
  try {
    run_pipeline(load(dir + "/typo.json"), opt);
    ADD_FAILURE() << "an unknown context_enums key was accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("typo.json"), std::string::npos) << m;
    EXPECT_NE(m.find("/eval/context_enums"), std::string::npos) << m;
    EXPECT_NE(m.find("'speed_mms' is no argument of any tool"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(dir + "/never"));
}

}  // namespace
}  // namespace russ
