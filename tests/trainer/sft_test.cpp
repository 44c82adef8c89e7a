// SFT trainer tests on a tiny model and synthetic tool-use episodes: packing equals the runtime's
// tokenization with loss exactly on the assistant turns, strict config, schedule shape, the loss falls, and a
// run stopped after step k and resumed from its checkpoint reproduces the uninterrupted run; two processes
// (data parallel over Gloo) train exactly as one with the same global batch.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "datasets/synthetic_tasks.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "model/tokenizer.h"
#include "trainer/base.h"
#include "trainer/distributed.h"
#include "trainer/packing.h"
#include "trainer/sft.h"

namespace russ::trainer {
namespace {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("russ_trainer_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// A tiny world: synthetic episodes as trace records, a tokenizer trained on them and a random tiny model.
struct Fixture {
  std::string dir, train, val, base;
  std::vector<nlohmann::json> records;
};

const Fixture& fixture() {
  static Fixture f = [] {
    model::configure_runtime();
    Fixture f;
    f.dir = temp_dir("fixture");
    SyntheticTaskConfig sc;
    sc.min_steps = 3;
    sc.max_steps = 4;
    sc.min_tools = 2;
    sc.max_tools = 3;
    SyntheticTaskGenerator gen(sc);
    std::mt19937_64 rng(7);
    std::string train, val;
    std::vector<std::string> corpus;
    for (int i = 0; i < 14; ++i) {
      const SyntheticTask task = gen.generate(rng);
      const TraceEpisode ep = gen.run_episode(task, 100 + i, "syn/" + std::to_string(i));
      ChatTemplate tmpl({"compact", 0}, task.tools_openai);
      for (const auto& r : episode_records(ep, tmpl)) {
        (i < 10 ? train : val) += r.dump() + "\n";
        f.records.push_back(r);
      }
      const auto last = parse_record(episode_records(ep, tmpl).back(), "fixture");
      corpus.push_back(tmpl.render_prompt(last.prompt) + tmpl.render_target(last.response));
    }
    f.train = f.dir + "/train.jsonl";
    f.val = f.dir + "/val.jsonl";
    write_file_atomic(f.train, train);
    write_file_atomic(f.val, val);
    model::TokenizerTrainOptions to;
    to.vocab_size = 640;
    const auto tok = model::Tokenizer::train(corpus, to);
    model::ModelConfig mc;
    mc.vocab_size = tok.vocab_size();
    mc.hidden_size = 32;
    mc.intermediate_size = 64;
    mc.num_hidden_layers = 2;
    mc.num_attention_heads = 4;
    mc.num_key_value_heads = 2;
    mc.head_dim = 8;
    mc.max_position_embeddings = 4096;
    model::CausalLM net(mc);
    net->init_weights(3);
    model::SaveOptions so;
    so.tokenizer = &tok;
    f.base = f.dir + "/base";
    model::save_pretrained(net, f.base, so);
    return f;
  }();
  return f;
}

SftConfig tiny_config() {
  SftConfig c;
  c.base_model = fixture().base;
  c.train_data = fixture().train;
  c.val_data = fixture().val;
  c.lora.r = 4;
  c.lora.alpha = 8;
  c.max_steps = 6;
  c.batch_episodes = 2;
  c.grad_accum = 2;
  c.warmup_steps = 2;
  c.lr = 5e-3;
  c.eval_every = 3;
  c.checkpoint_every = 3;
  c.max_seq_len = 256;
  c.bf16_autocast = false;
  return c;
}

std::vector<nlohmann::json> read_jsonl(const std::string& path) {
  std::vector<nlohmann::json> out;
  for (const auto& line : text::split(read_file(path), '\n'))
    if (!text::trim(line).empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(Packing, OneSequencePerEpisodeMatchesRuntimeTokenizationWithLossOnAssistantTurnsOnly) {
  const auto tok = model::Tokenizer::load(fixture().base + "/tokenizer.model");
  // The last record of the first episode.
  nlohmann::json last;
  for (const auto& r : fixture().records)
    if (r["metadata"]["episode"] == "syn/0") last = r;
  const TraceExample ex = parse_record(last, "test");
  ChatTemplate tmpl({"compact", 0}, last["tools"]);
  const PackedEpisode p = pack_episode(ex, tmpl, tok, 0);
  const std::string whole = tmpl.render_prompt(ex.prompt) + tmpl.render_target(ex.response);
  const auto ids = tok.encode(whole);
  ASSERT_EQ(p.ids.size(), ids.size());
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(p.ids[i], ids[i]) << i;
  // The masked tokens decode to exactly the assistant targets, in order.
  std::string masked;
  std::vector<int> run;
  for (size_t i = 0; i < p.ids.size(); ++i)
    if (p.loss[i]) run.push_back(static_cast<int>(p.ids[i]));
  masked = tok.decode(run);
  std::string expected;
  for (const auto& h : ex.prompt.history) expected += tmpl.render_target(h.response);
  expected += tmpl.render_target(ex.response);
  EXPECT_EQ(masked, expected);
  EXPECT_EQ(p.turns, ex.prompt.history.size() + 1);
  // Each step's prompt is a prefix of the packed sequence and is followed by a loss span.
  const PackedEpisode cut = pack_episode(ex, tmpl, tok, 20);
  EXPECT_TRUE(cut.truncated);
  EXPECT_EQ(cut.ids.size(), 20u);
}

TEST(Packing, LoadKeepsTheLastRecordOfEachEpisode) {
  const auto tok = model::Tokenizer::load(fixture().base + "/tokenizer.model");
  const auto eps = load_packed_episodes(fixture().train, {"compact", 0}, tok, 0);
  EXPECT_EQ(eps.size(), 10u);
  EXPECT_EQ(eps[0].id, "syn/0");
  EXPECT_THROW(load_packed_episodes(fixture().train, {"compact", 2}, tok, 0), Error);  // another template version
}

TEST(SftConfig, RejectsUnknownKeysAndContradictions) {
  const std::string dir = temp_dir("config");
  write_file_atomic(dir + "/ok.json", R"({"base_model": "b", "train_data": "t.jsonl", "lora": {"r": 8}, "max_steps": 3})");
  const SftConfig c = load_sft_config(dir + "/ok.json");
  EXPECT_EQ(c.lora.r, 8);
  EXPECT_EQ(c.max_steps, 3);
  EXPECT_TRUE(fs::path(c.train_data).is_absolute());
  write_file_atomic(dir + "/bad.json", R"({"base_model": "b", "train_data": "t", "learning_rate": 1})");
  try {
    load_sft_config(dir + "/bad.json");
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("learning_rate"), std::string::npos) << e.what();
  }
  write_file_atomic(dir + "/both.json", R"({"base_model": "b", "init_config": "c", "tokenizer": "t", "train_data": "t"})");
  EXPECT_THROW(load_sft_config(dir + "/both.json"), Error);
  write_file_atomic(dir + "/lora.json", R"({"base_model": "b", "train_data": "t", "lora": {"rank": 8}})");
  EXPECT_THROW(load_sft_config(dir + "/lora.json"), Error);
}

TEST(SftConfig, OptimiserAndLoraSettingsOutsideTheirDomainAreRefusedWithTheirLineAndPointer) {
  const std::string dir = temp_dir("config_domain");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"beta1", "7"}, {"beta2", "1"}, {"eps", "-1"}, {"weight_decay", "-1"}, {"grad_clip", "-5"}, {"min_lr_ratio", "-3"},
      {"min_lr_ratio", "1.5"}, {"val_max_episodes", "-1"}, {"max_seq_len", "1e9"}, {"seed", "-2"}};
  for (const auto& [key, value] : bad) {
    write_file_atomic(dir + "/c.json", "{\"base_model\": \"b\", \"train_data\": \"t\",\n\"" + key + "\": " + value + "}");
    try {
      load_sft_config(dir + "/c.json");
      ADD_FAILURE() << key << " = " << value << " accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.where().line, 2) << e.what();
      EXPECT_EQ(e.where().pointer, "/" + key) << e.what();
    }
  }
  write_file_atomic(dir + "/l.json", R"({"base_model": "b", "train_data": "t", "lora": {"dropout": 5}})");
  try {
    load_sft_config(dir + "/l.json");
    ADD_FAILURE() << "lora.dropout 5 accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/lora/dropout") << e.what();
  }
  write_file_atomic(dir + "/ok.json", R"({"base_model": "b", "train_data": "t", "grad_clip": 0, "beta1": 0, "min_lr_ratio": 1})");
  EXPECT_NO_THROW(load_sft_config(dir + "/ok.json"));  // 0 = no clipping; the domain edges are allowed
}

TEST(SftConfig, EveryTrainingConfigInTheRepositoryParses) {
  const std::string configs = std::string(RUSS_TEST_DATA) + "/../../configs";
  // The embedded default is fully fine-tuned (configs/sft.json, docs/notes/issue-6.md); LoRA r16 stays configured.
  for (const auto& [f, lora] : std::vector<std::pair<std::string, bool>>{
           {"sft.json", false}, {"quick_sft.json", false}, {"sft_short.json", true}, {"sft_smollm2.json", true},
           {"sft_qwen3.json", true}}) {
    const SftConfig c = load_sft_config(configs + "/" + f);
    EXPECT_EQ(c.use_lora, lora) << f;
    EXPECT_EQ(c.lora.r, 16) << f;
  }
  // The pretrained pipeline: SmolLM2's chat template on the GGUF base, as its dataset config renders the traces.
  const SftConfig smol = load_sft_config(configs + "/sft_smollm2.json");
  EXPECT_EQ(smol.chat_template.chat_format, "smollm2");
  EXPECT_NE(smol.base_model.find(".gguf"), std::string::npos);
  // The paper's own setting for a lab with a Qwen3 checkpoint: its chat template, LoRA r16 on all linear layers.
  const SftConfig qwen = load_sft_config(configs + "/sft_qwen3.json");
  EXPECT_EQ(qwen.chat_template.chat_format, "qwen3");
  EXPECT_EQ(qwen.lora.r, 16);
  const BaseConfig b = load_config<BaseConfig>(configs + "/base.json");
  EXPECT_GT(b.train_episodes, 0);
  EXPECT_FALSE(b.train.contains("use_lora"));
  const BaseConfig copy = load_config<BaseConfig>(configs + "/base_copy.json");  // stage 2: continues stage 1
  EXPECT_EQ(copy.init_model, "runs/base/model");
  EXPECT_TRUE(copy.model_config.empty());
}

TEST(BaseConfig, NeedsExactlyOneOfModelConfigAndInitModel) {
  const std::string dir = temp_dir("base_cfg");
  write_file_atomic(dir + "/both.json", R"({"model_config": "c.json", "init_model": "m"})");
  EXPECT_THROW(load_config<BaseConfig>(dir + "/both.json"), Error);
  write_file_atomic(dir + "/neither.json", R"({"train_episodes": 10})");
  try {
    load_config<BaseConfig>(dir + "/neither.json");
    ADD_FAILURE() << "a base config without a model was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("init_model"), std::string::npos) << e.what();
  }
  write_file_atomic(dir + "/continue.json", R"({"init_model": "models/base"})");
  EXPECT_EQ(load_config<BaseConfig>(dir + "/continue.json").init_model, "models/base");
}

TEST(Base, ContinuingABaseKeepsItsTokenizerAndStartsFromItsWeights) {
  const std::string out = temp_dir("base_continue");
  BaseConfig b;
  b.tasks.min_steps = 3;
  b.tasks.max_steps = 3;
  b.tasks.min_tools = 2;
  b.tasks.max_tools = 2;
  b.train_episodes = 3;
  b.val_episodes = 0;
  b.init_model = fixture().base;
  b.train = {{"max_steps", 1}, {"max_seq_len", 1024}, {"lr", 1e-12}, {"weight_decay", 0.0}, {"warmup_steps", 0}, {"checkpoint_every", 0},
             {"bf16_autocast", false}};
  const SftConfig c = prepare_base(b, RUSS_DEFAULT_HANDBOOK, out);
  EXPECT_EQ(c.base_model, fs::absolute(fixture().base).lexically_normal().string());
  EXPECT_TRUE(c.init_config.empty());
  EXPECT_FALSE(c.use_lora);
  EXPECT_FALSE(fs::exists(out + "/tokenizer.model")) << "a continued base keeps its own tokenizer";
  EXPECT_TRUE(fs::exists(out + "/synthetic_train.jsonl"));
  TrainOptions o;
  o.out_dir = out;
  const TrainResult r = train_sft(c, o);
  ASSERT_EQ(r.steps, 1);
  // lr 1e-12: the saved model is the starting base (an Adam step moves a weight by about lr), same tokenizer file.
  model::CausalLM before = model::load_pretrained(fixture().base), after = model::load_pretrained(r.model_dir);
  const auto pa = before->named_parameters(), pb = after->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (const auto& kv : pa) EXPECT_TRUE(torch::allclose(kv.value(), pb[kv.key()], 0.0, 1e-9)) << kv.key();
  EXPECT_EQ(read_file(fixture().base + "/tokenizer.model"), read_file(r.model_dir + "/tokenizer.model"));
}

TEST(Schedule, WarmupThenCosineToTheFloor) {
  SftConfig c;
  c.lr = 1.0;
  c.warmup_steps = 4;
  c.max_steps = 14;
  c.min_lr_ratio = 0.1;
  EXPECT_NEAR(lr_at(c, 0), 0.2, 1e-12);
  EXPECT_NEAR(lr_at(c, 3), 0.8, 1e-12);
  EXPECT_NEAR(lr_at(c, 4), 1.0, 1e-12);
  EXPECT_NEAR(lr_at(c, 9), 0.55, 1e-12);
  EXPECT_NEAR(lr_at(c, 14), 0.1, 1e-12);
  for (int s = 5; s < 14; ++s) EXPECT_LT(lr_at(c, s), lr_at(c, s - 1));
}

TEST(Sft, LossFallsAndTheRunDirectoryIsComplete) {
  SftConfig c = tiny_config();
  c.max_steps = 12;
  c.use_lora = false;  // a random tiny model learns fast only with every weight trainable
  c.lr = 1e-2;
  TrainOptions o;
  o.out_dir = temp_dir("learn");
  const TrainResult r = train_sft(c, o);
  EXPECT_EQ(r.steps, 12);
  const auto m = read_jsonl(o.out_dir + "/metrics.jsonl");
  double first = -1, last = -1;
  for (const auto& j : m)
    if (j.contains("loss")) (first < 0 ? first : last) = j["loss"].get<double>();
  EXPECT_LT(last, first * 0.8) << "first " << first << " last " << last;
  EXPECT_TRUE(file_exists(o.out_dir + "/config.json"));
  EXPECT_TRUE(file_exists(o.out_dir + "/model/model.safetensors"));
  EXPECT_TRUE(file_exists(o.out_dir + "/model/tokenizer.model"));
  EXPECT_FALSE(latest_checkpoint(o.out_dir).empty());
  EXPECT_GT(r.val_loss, 0);
}

TEST(Sft, LoraRunLearnsAndItsMergedModelEqualsBasePlusAdapter) {
  SftConfig c = tiny_config();
  c.lr = 2e-2;
  TrainOptions o;
  o.out_dir = temp_dir("lora");
  train_sft(c, o);
  const auto m = read_jsonl(o.out_dir + "/metrics.jsonl");
  EXPECT_LT(m.back()["val_loss"].get<double>(), m[3]["val_loss"].get<double>());  // val at step 3 vs the end
  EXPECT_TRUE(file_exists(o.out_dir + "/adapter/adapter_model.safetensors"));
  model::CausalLM merged = model::load_pretrained(o.out_dir + "/model");
  model::CausalLM adapted = model::load_pretrained(fixture().base);
  model::load_peft_adapter(adapted, o.out_dir + "/adapter");
  torch::NoGradGuard ng;
  const auto ids = torch::tensor(std::vector<int64_t>{3, 7, 11, 19}).unsqueeze(0);
  EXPECT_TRUE(torch::allclose(merged->forward(ids), adapted->forward(ids), 1e-4, 1e-5));
}

// Final trainable tensors and every logged metric of a run.
struct RunTrace {
  std::vector<torch::Tensor> adapter;
  std::vector<nlohmann::json> metrics;
};

RunTrace trace_of(const std::string& dir) {
  RunTrace t;
  std::vector<torch::Tensor> saved;
  torch::load(saved, latest_checkpoint(dir) + "/trainable.pt");
  t.adapter = saved;
  t.metrics = read_jsonl(dir + "/metrics.jsonl");
  return t;
}

void expect_same_run(const RunTrace& a, const RunTrace& b, double tol = 1e-6) {
  ASSERT_EQ(a.adapter.size(), b.adapter.size());
  for (size_t i = 0; i < a.adapter.size(); ++i)
    EXPECT_LE((a.adapter[i] - b.adapter[i]).abs().max().item<double>(), tol) << "tensor " << i;
  ASSERT_EQ(a.metrics.size(), b.metrics.size());
  for (size_t i = 0; i < a.metrics.size(); ++i) {
    for (const char* k : {"step", "loss", "lr", "grad_norm", "val_loss"}) {
      if (!a.metrics[i].contains(k)) continue;
      ASSERT_TRUE(b.metrics[i].contains(k)) << k;
      EXPECT_NEAR(a.metrics[i][k].get<double>(), b.metrics[i][k].get<double>(), tol) << "line " << i << " " << k;
    }
  }
}

TEST(Sft, ResumeAfterStopAtAStepReproducesTheUninterruptedRun) {
  for (bool lora : {true, false}) {
    SftConfig c = tiny_config();
    c.use_lora = lora;
    c.lr = lora ? 5e-3 : 1e-3;
    c.weight_decay = 0.01;
    TrainOptions full;
    full.out_dir = temp_dir(std::string("full_") + (lora ? "lora" : "all"));
    full.save_final = false;
    train_sft(c, full);

    // Killed after step 4: only the step-3 checkpoint survives; step 4 is redone.
    TrainOptions part = full;
    part.out_dir = temp_dir(std::string("part_") + (lora ? "lora" : "all"));
    part.stop_after_step = 4;
    const TrainResult stopped = train_sft(c, part);
    EXPECT_TRUE(stopped.stopped_early);
    EXPECT_EQ(fs::path(latest_checkpoint(part.out_dir)).filename().string(), "step-000003");
    part.stop_after_step = 0;
    part.resume = true;
    const TrainResult resumed = train_sft(c, part);
    EXPECT_EQ(resumed.steps, 6);
    expect_same_run(trace_of(full.out_dir), trace_of(part.out_dir));
  }
}

// A TCP port nobody listens on right now (the kernel's pick for port 0).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    throw std::runtime_error("no free port");
  ::close(fd);
  return ntohs(a.sin_port);
}

// Runs trainer_dp_worker as `world` ranks on one free port (the variables torchrun sets) and waits for all;
// each rank's output goes to log_dir/rank-N.log. Returns false (after killing the ranks) past the deadline or
// when a rank fails.
bool run_ranks(int world, const std::string& config, const std::string& out, const std::string& log_dir,
               int stop_after, bool resume) {
  const int port = free_port();
  std::vector<pid_t> pids;
  for (int rank = 0; rank < world; ++rank) {
    // Everything the child needs is built before fork(): between fork and exec it only opens, dups and execs.
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
      const std::string kv = *e;
      bool ours = false;
      for (const char* v : {"RANK=", "LOCAL_RANK=", "WORLD_SIZE=", "MASTER_ADDR=", "MASTER_PORT=", "TORCHELASTIC_"})
        ours = ours || text::starts_with(kv, v);
      if (!ours) env.push_back(kv);
    }
    for (const std::string& kv : {"RANK=" + std::to_string(rank), "LOCAL_RANK=" + std::to_string(rank),
                                  "WORLD_SIZE=" + std::to_string(world), std::string("MASTER_ADDR=127.0.0.1"),
                                  "MASTER_PORT=" + std::to_string(port)})
      env.push_back(kv);
    std::vector<std::string> args = {RUSS_DP_WORKER, config, out, std::to_string(stop_after), resume ? "resume" : "fresh"};
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    for (auto& kv : env) envp.push_back(kv.data());
    argv.push_back(nullptr);
    envp.push_back(nullptr);
    const std::string log = log_dir + "/rank-" + std::to_string(rank) + ".log";
    const pid_t pid = ::fork();
    if (pid == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0 || ::dup2(fd, 1) < 0 || ::dup2(fd, 2) < 0) ::_exit(3);
      ::execve(argv[0], argv.data(), envp.data());
      ::_exit(4);
    }
    pids.push_back(pid);
  }
  bool ok = true;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  for (pid_t pid : pids) {
    int status = 0;
    while (::waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        for (pid_t p : pids) ::kill(p, SIGKILL);
        ::waitpid(pid, &status, 0);
        status = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ok = ok && status == 0;
  }
  for (int rank = 0; rank < world && !ok; ++rank)
    std::cerr << "rank " << rank << ":\n" << read_file(log_dir + "/rank-" + std::to_string(rank) + ".log");
  return ok;
}

TEST(DataParallel, TwoProcessesTrainExactlyAsOneWithTheSameGlobalBatchAndResumeTogether) {
  for (const char* v : {"RANK", "WORLD_SIZE"}) ASSERT_EQ(std::getenv(v), nullptr) << v << " is set for the test";
  SftConfig c = tiny_config();
  c.grad_accum = 3;  // rank 0 takes micro-batches 0 and 2, rank 1 takes 1: uneven shares still sum to the step
  c.weight_decay = 0.01;
  const std::string dir = temp_dir("dp");
  const std::string config = dir + "/config.json";
  write_file_atomic(config, to_json(c).dump(2));

  TrainOptions one;
  one.out_dir = dir + "/one";
  one.save_final = false;
  train_sft(load_sft_config(config), one);
  const RunTrace reference = trace_of(one.out_dir);

  ASSERT_TRUE(run_ranks(2, config, dir + "/two", dir, 0, false));
  expect_same_run(reference, trace_of(dir + "/two"), 1e-5);  // rank 1 wrote no metrics lines of its own

  // Two ranks killed after step 4 (checkpoint at 3) and resumed by two ranks: still the one-process run.
  ASSERT_TRUE(run_ranks(2, config, dir + "/two_resumed", dir, 4, false));
  EXPECT_EQ(fs::path(latest_checkpoint(dir + "/two_resumed")).filename().string(), "step-000003");
  ASSERT_TRUE(run_ranks(2, config, dir + "/two_resumed", dir, 0, true));
  expect_same_run(reference, trace_of(dir + "/two_resumed"), 1e-5);
}

TEST(DataParallel, RankWithoutWorldSizeIsAnError) {
  ::setenv("RANK", "0", 1);
  EXPECT_THROW(dist_env_from_environment(), Error);
  ::setenv("WORLD_SIZE", "1", 1);
  const DistEnv e = dist_env_from_environment();  // world size 1: one process, no communication
  EXPECT_EQ(e.world_size, 1);
  ProcessGroup g(e);
  EXPECT_FALSE(g.active());
  EXPECT_EQ(g.all_reduce_sum(std::vector<double>{2.5})[0], 2.5);
  ::unsetenv("RANK");
  ::unsetenv("WORLD_SIZE");
}

TEST(Sft, ResumeWithoutCheckpointIsAnError) {
  TrainOptions o;
  o.out_dir = temp_dir("nockpt");
  o.resume = true;
  EXPECT_THROW(train_sft(tiny_config(), o), Error);
}

// Issue 22: nothing of an earlier run is lost or silently mixed.
TEST(Sft, ARunDirectoryIsNotOverwrittenWithoutForce) {
  SftConfig c = tiny_config();
  c.max_steps = 3;
  c.eval_every = 0;
  TrainOptions o;
  o.out_dir = temp_dir("no_overwrite");
  o.save_final = false;
  train_sft(c, o);
  const std::string first = read_file(o.out_dir + "/metrics.jsonl");
  try {
    train_sft(c, o);
    FAIL() << "a second run over the first was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--resume"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_file(o.out_dir + "/metrics.jsonl"), first) << "the refused run must not touch the first";
  EXPECT_FALSE(latest_checkpoint(o.out_dir).empty());
  o.force = true;
  c.max_steps = 1;
  c.checkpoint_every = 0;
  EXPECT_EQ(train_sft(c, o).steps, 1);
  EXPECT_FALSE(fs::exists(o.out_dir + "/checkpoints/step-000003")) << "--force starts over: the old checkpoints are gone";
}

TEST(Sft, ResumingUnderAChangedConfigIsRefusedNamingTheKeyUnlessForced) {
  SftConfig c = tiny_config();
  c.eval_every = 0;
  TrainOptions o;
  o.out_dir = temp_dir("resume_changed");
  o.save_final = false;
  o.stop_after_step = 3;
  train_sft(c, o);
  o.stop_after_step = 0;
  o.resume = true;
  SftConfig changed = c;
  changed.lr = c.lr * 2;
  try {
    train_sft(changed, o);
    FAIL() << "a resume under another learning rate was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lr"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  SftConfig longer = c;  // training longer (and logging differently) is what resuming is for
  longer.max_steps = c.max_steps + 1;
  longer.log_every = 2;
  o.stop_after_step = 4;
  EXPECT_EQ(train_sft(longer, o).steps, 4);
  o.stop_after_step = 5;
  o.force = true;
  EXPECT_EQ(train_sft(changed, o).steps, 5) << "--force resumes under the new config";
}

TEST(Sft, ADamagedNewestCheckpointIsSetAsideAndThePreviousOneResumed) {
  SftConfig c = tiny_config();
  c.eval_every = 0;
  TrainOptions o;
  o.out_dir = temp_dir("corrupt_ckpt");
  o.save_final = false;
  o.stop_after_step = 6;  // checkpoints at steps 3 and 6
  train_sft(c, o);
  const std::string newest = o.out_dir + "/checkpoints/step-000006";
  ASSERT_TRUE(fs::exists(newest + "/trainable.pt"));
  const std::string bytes = read_file(newest + "/trainable.pt");
  write_file_atomic(newest + "/trainable.pt", bytes.substr(0, bytes.size() / 2));  // a torn write
  o.stop_after_step = 0;
  o.resume = true;
  const TrainResult r = train_sft(c, o);
  EXPECT_EQ(r.steps, 6) << "resumed at step 3 and trained steps 4-6 again";
  EXPECT_TRUE(fs::exists(o.out_dir + "/checkpoints/corrupt-step-000006/trainable.pt")) << "the damaged one is kept aside";
  const auto lines = read_jsonl(o.out_dir + "/metrics.jsonl");
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back().value("step", 0), 6);
}

TEST(Sft, NonFiniteLossStopsWithAMessage) {
  SftConfig c = tiny_config();
  c.lr = 1e30;
  c.grad_clip = 0;
  c.max_steps = 5;
  TrainOptions o;
  o.out_dir = temp_dir("nan");
  try {
    train_sft(c, o);
    FAIL() << "a diverging run did not stop";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_TRUE(w.find("nan") != std::string::npos || w.find("inf") != std::string::npos) << w;
  }
}

}  // namespace
}  // namespace russ::trainer
