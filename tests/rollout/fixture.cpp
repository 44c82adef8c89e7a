// The rollout / PPO test fixture (see fixture.h).
#include "tests/rollout/fixture.h"

#include <filesystem>
#include <unistd.h>

#include "common/files.h"
#include "datasets/chat_template.h"
#include "datasets/trace.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "model/transformer.h"
#include "reward/protocol.h"
#include "trainer/sft.h"

namespace russ::testing {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("russ_rollout_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

namespace {
const char* const kQueries[] = {"Wrap up the scan.", "The examination is complete.", "End the session now.",
                                "All views are stored; close the exam.", "Stop here, we are done.", "Finish up please."};
// One single-turn episode of the easy task: query i, the given call with a short thought.
TraceEpisode easy_episode(const std::string& prefix, int i, const nlohmann::json& tools, const ToolCall& call,
                          const std::string& thought) {
  TraceEpisode ep;
  ep.id = prefix + "/" + std::to_string(i);
  ep.guideline = "easy";
  ep.split = "train";
  ep.seed = static_cast<uint64_t>(i);
  ep.query = kQueries[i % 6];
  ep.guideline_text = "1. Call finish with status success.";
  ep.tools = tools;
  TraceTurn t;
  t.call = call;
  t.response = render_response(thought, t.call);
  t.source = "synthetic";
  ep.turns.push_back(t);
  ep.success = true;
  return ep;
}

}  // namespace

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

const PpoFixture& ppo_fixture() {
  static const PpoFixture f = [] {
    model::configure_runtime();
    PpoFixture f;
    f.dir = temp_dir("fixture");
    f.handbook = RUSS_DEFAULT_HANDBOOK;
    const nlohmann::json tools = handbook().catalog.openai_tools();
    const ChatTemplate tmpl({"compact", 0}, tools);
    std::string train, val;
    std::vector<std::string> corpus;
    for (int i = 0; i < 12; ++i) {
      const TraceEpisode ep = easy_episode("easy", i, tools, ToolCall{"finish", {{"status", "success"}}}, "The exam is done.");
      const TraceTurn& t = ep.turns.front();
      corpus.push_back(t.response + "<|im_end|>");
      for (const auto& r : episode_records(ep, tmpl)) (i < 10 ? train : val) += r.dump() + "\n";
      corpus.push_back(tmpl.render_prompt(ep.prompt_before(0)) + tmpl.render_target(t.response));
    }
    // Every tool's call shape, so the tokenizer knows the catalog's words.
    for (const auto& t : tools) corpus.push_back("<tool>{\"name\": \"" + t["function"]["name"].get<std::string>() + "\", \"arguments\": " +
                                                 t["function"]["parameters"].dump() + "}</tool>");
    f.train = f.dir + "/train.jsonl";
    f.val = f.dir + "/val.jsonl";
    write_file_atomic(f.train, train);
    write_file_atomic(f.val, val);
    model::TokenizerTrainOptions to;
    to.vocab_size = 1000;
    const auto tok = model::Tokenizer::train(corpus, to);
    model::ModelConfig mc;
    mc.vocab_size = tok.vocab_size();
    mc.hidden_size = 32;
    mc.intermediate_size = 64;
    mc.num_hidden_layers = 2;
    mc.num_attention_heads = 4;
    mc.num_key_value_heads = 2;
    mc.head_dim = 8;
    mc.max_position_embeddings = 16384;
    model::CausalLM net(mc);
    net->init_weights(5);
    model::SaveOptions so;
    so.tokenizer = &tok;
    f.policy = f.dir + "/policy";
    model::save_pretrained(net, f.policy, so);
    return f;
  }();
  return f;
}

}  // namespace russ::testing

namespace russ::testing {

const std::string& warm_policy() {
  static const std::string dir = [] {
    const PpoFixture& f = ppo_fixture();
    const nlohmann::json tools = handbook().catalog.openai_tools();
    const ChatTemplate tmpl({"compact", 0}, tools);
    const std::vector<ToolCall> calls = {ToolCall{"finish", {{"status", "success"}}}, ToolCall{"finish", {{"status", "failed"}}},
                                         ToolCall{"voice_guidance", {{"instruction", "hold_still"}, {"message", "Hold still."}}},
                                         ToolCall{"finish", {{"status", "failed"}}}};
    std::string sft;
    for (int i = 0; i < 48; ++i) {  // the call rotates independently of the query: a prior, not a rule
      const TraceEpisode ep = easy_episode("warm", i, tools, calls[(i / 6 + i) % calls.size()], "Done.");
      for (const auto& r : episode_records(ep, tmpl)) sft += r.dump() + "\n";
    }
    write_file_atomic(f.dir + "/warm.jsonl", sft);
    trainer::SftConfig c;
    c.base_model = f.policy;
    c.train_data = f.dir + "/warm.jsonl";
    c.use_lora = false;
    c.chat_template = {"compact", 0};
    c.max_seq_len = 4096;
    c.max_steps = 60;
    c.batch_episodes = 4;
    c.grad_accum = 1;
    c.lr = 1e-2;
    c.warmup_steps = 5;
    c.bf16_autocast = false;
    c.eval_every = 0;
    c.checkpoint_every = 0;
    trainer::TrainOptions o;
    o.out_dir = f.dir + "/warm";
    trainer::train_sft(c, o);
    return o.out_dir + "/model";
  }();
  return dir;
}

}  // namespace russ::testing
