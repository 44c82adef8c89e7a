// The SFT loop (see sft.h). train_sft() is the algorithm; the helpers above it are the plumbing.
#include "trainer/sft.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>

#include <time.h>

#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "common/text.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "trainer/distributed.h"
#include "trainer/packing.h"
#include "trainer/run_files.h"

namespace russ::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ---- model ---------------------------------------------------------------------------------------------

model::Tokenizer load_tokenizer(const SftConfig& cfg) {
  if (!cfg.base_model.empty()) return model::load_tokenizer_for(cfg.base_model);  // a model dir's or a .gguf's own
  if (!file_exists(cfg.tokenizer)) fail(Location{cfg.tokenizer}, "no tokenizer file", "give a tokenizer.model or tokenizer.json");
  return model::Tokenizer::load(cfg.tokenizer);
}

model::CausalLM build_model(const SftConfig& cfg, const model::Tokenizer& tok) {
  model::CausalLM net{nullptr};
  if (!cfg.base_model.empty()) {
    net = model::load_pretrained(cfg.base_model, {"cpu", "float32"});
  } else {
    model::ModelConfig mc = model::load_model_config(cfg.init_config);
    mc.vocab_size = tok.vocab_size();
    mc.torch_dtype = "float32";
    net = model::CausalLM(mc);
    net->init_weights(cfg.seed);
  }
  if (net->config().vocab_size < tok.vocab_size())
    fail("the model's vocabulary (" + std::to_string(net->config().vocab_size) + ") is smaller than the tokenizer's (" +
         std::to_string(tok.vocab_size()) + ")");
  if (cfg.use_lora) net->add_lora(cfg.lora);
  net->train();
  return net;
}

std::vector<torch::Tensor> trainable_parameters(const model::CausalLM& net) {
  std::vector<torch::Tensor> out;
  for (const auto& p : net->parameters())
    if (p.requires_grad()) out.push_back(p);
  return out;
}

// Weight decay on matrices only (not norms) — for LoRA every trainable tensor is a matrix.
torch::optim::AdamW make_optimizer(const SftConfig& cfg, const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> decay, no_decay;
  for (const auto& p : params) (p.dim() >= 2 ? decay : no_decay).push_back(p);
  auto options = [&](double wd) {
    return std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(cfg.lr)
                                                            .betas({cfg.beta1, cfg.beta2})
                                                            .eps(cfg.eps)
                                                            .weight_decay(wd));
  };
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, options(cfg.weight_decay));
  if (!no_decay.empty()) groups.emplace_back(no_decay, options(0.0));
  return torch::optim::AdamW(groups, torch::optim::AdamWOptions(cfg.lr));
}

void set_lr(torch::optim::AdamW& optim, double lr) {
  for (auto& g : optim.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
}

// ---- data ----------------------------------------------------------------------------------------------

// Where the loop is in the data: epoch e visits the episodes in a permutation seeded by (seed, e).
struct DataPosition {
  int64_t epoch = 0;
  int64_t cursor = 0;  // next index into the epoch's permutation
};

// The micro-batches (episode indices) of the next optimiser step; advances `pos`.
std::vector<std::vector<size_t>> next_step_batches(const SftConfig& cfg, size_t n, DataPosition& pos,
                                                   std::vector<size_t>& order) {
  std::vector<std::vector<size_t>> out(cfg.grad_accum);
  for (auto& mb : out) {
    for (int b = 0; b < cfg.batch_episodes; ++b) {
      if (pos.cursor >= static_cast<int64_t>(n)) {
        ++pos.epoch;
        pos.cursor = 0;
        order = epoch_order(n, cfg.seed, pos.epoch);
      }
      mb.push_back(order[pos.cursor++]);
    }
  }
  return out;
}

// Sum of token losses over the assistant tokens of a micro-batch (right-padded), and its sequence tokens.
std::pair<torch::Tensor, int64_t> batch_loss_sum(model::CausalLM& net, const std::vector<PackedEpisode>& data,
                                                 const std::vector<size_t>& batch, bool bf16) {
  int64_t len = 0;
  for (size_t i : batch) len = std::max<int64_t>(len, static_cast<int64_t>(data[i].ids.size()));
  const int64_t b = static_cast<int64_t>(batch.size());
  std::vector<int64_t> ids(b * len, 0), mask(b * len, 0), sel;
  int64_t tokens = 0;
  for (int64_t r = 0; r < b; ++r) {
    const PackedEpisode& ep = data[batch[r]];
    for (size_t t = 0; t < ep.ids.size(); ++t) {
      ids[r * len + t] = ep.ids[t];
      mask[r * len + t] = 1;
      // position t predicts token t + 1
      if (t + 1 < ep.ids.size() && ep.loss[t + 1]) sel.push_back(r * (len - 1) + static_cast<int64_t>(t));
    }
    tokens += static_cast<int64_t>(ep.ids.size());
  }
  const torch::Tensor ids_t = torch::tensor(ids).view({b, len});
  const bool padded = tokens != b * len;
  const torch::Tensor mask_t = padded ? torch::tensor(mask).view({b, len}) : torch::Tensor();
  const torch::Tensor sel_t = torch::tensor(sel);
  model::CpuAutocastBf16 autocast(bf16);
  const torch::Tensor hidden = net->hidden_states(ids_t, mask_t);  // [b, len, H]
  const torch::Tensor h = hidden.slice(1, 0, len - 1).reshape({-1, hidden.size(-1)}).index_select(0, sel_t);
  const torch::Tensor logits = net->logits(h).to(torch::kFloat32);
  const torch::Tensor targets = ids_t.slice(1, 1, len).reshape({-1}).index_select(0, sel_t);
  return {torch::nn::functional::cross_entropy(
              logits, targets, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kSum)),
          tokens};
}

size_t loss_tokens(const std::vector<PackedEpisode>& data, const std::vector<std::vector<size_t>>& batches) {
  size_t n = 0;
  for (const auto& mb : batches)
    for (size_t i : mb) n += data[i].loss_tokens();
  return n;
}

// Mean assistant-token loss over the validation episodes (one at a time, no autograd); with several ranks each
// takes every world_size-th episode and the sums are all-reduced.
double validation_loss(model::CausalLM& net, const std::vector<PackedEpisode>& val, bool bf16, ProcessGroup& group) {
  torch::NoGradGuard no_grad;
  net->eval();
  double sum = 0, n = 0;
  for (size_t i = group.rank(); i < val.size(); i += group.world_size()) {
    sum += batch_loss_sum(net, val, {i}, bf16).first.item<double>();
    n += static_cast<double>(val[i].loss_tokens());
  }
  net->train();
  const std::vector<double> total = group.all_reduce_sum({sum, n});
  return total[1] > 0 ? total[0] / total[1] : 0.0;
}

// ---- checkpoints ---------------------------------------------------------------------------------------

struct TrainerState {
  int step = 0;
  DataPosition pos;
  double last_loss = 0, val_loss = -1;
};

void save_model_files(model::CausalLM& net, const SftConfig& cfg, const model::Tokenizer& tok, const std::string& dir,
                      bool merged_model) {
  if (cfg.use_lora) {
    model::save_peft_adapter(net, dir + "/adapter", cfg.base_model);
    if (!merged_model) return;
    net->merge_lora();
    model::SaveOptions so;
    so.tokenizer = &tok;
    model::save_pretrained(net, dir + "/model", so);
    net->unmerge_lora();
  } else {
    model::SaveOptions so;
    so.tokenizer = &tok;
    model::save_pretrained(net, dir + "/model", so);
  }
}

void save_checkpoint(const std::string& run_dir, const SftConfig& cfg, const TrainerState& st, model::CausalLM& net,
                     const std::vector<torch::Tensor>& params, torch::optim::AdamW& optim, const model::Tokenizer& tok) {
  const std::string tmp = begin_checkpoint(run_dir, st.step);
  torch::save(params, tmp + "/trainable.pt");
  torch::save(optim, tmp + "/optimizer.pt");
  save_rng_state(tmp + "/rng.pt");
  save_model_files(net, cfg, tok, tmp, /*merged_model=*/false);
  write_file_atomic(tmp + "/config.json", to_json(cfg).dump(2) + "\n");
  const json state = {{"step", st.step},           {"epoch", st.pos.epoch},  {"cursor", st.pos.cursor},
                      {"last_loss", st.last_loss}, {"val_loss", st.val_loss}, {"format", "russ-sft-checkpoint-v1"}};
  write_file_atomic(tmp + "/trainer_state.json", state.dump(2) + "\n");  // written last: marks the checkpoint complete
  publish_checkpoint(run_dir, st.step, cfg.keep_checkpoints);
}

TrainerState restore_checkpoint(const std::string& dir, const std::vector<torch::Tensor>& params,
                                torch::optim::AdamW& optim) {
  const json state = json::parse(read_file(dir + "/trainer_state.json"));
  TrainerState st;
  st.step = state.at("step").get<int>();
  st.pos.epoch = state.at("epoch").get<int64_t>();
  st.pos.cursor = state.at("cursor").get<int64_t>();
  st.last_loss = state.at("last_loss").get<double>();
  st.val_loss = state.at("val_loss").get<double>();
  restore_training_state(dir, params, optim, "model");
  return st;
}

bool finite(double x) { return std::isfinite(x); }

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

}  // namespace

double lr_at(const SftConfig& cfg, int step) {
  if (step < cfg.warmup_steps) return cfg.lr * static_cast<double>(step + 1) / static_cast<double>(cfg.warmup_steps + 1);
  const int decay_steps = std::max(1, cfg.max_steps - cfg.warmup_steps);
  const double progress = std::min(1.0, static_cast<double>(step - cfg.warmup_steps) / decay_steps);
  const double cosine = 0.5 * (1.0 + std::cos(M_PI * progress));
  return cfg.lr * (cfg.min_lr_ratio + (1.0 - cfg.min_lr_ratio) * cosine);
}

std::string latest_checkpoint(const std::string& run_dir) {
  const std::string root = run_dir + "/checkpoints";
  if (!is_directory(root)) return "";
  std::string best;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && text::starts_with(name, "step-") && file_exists(e.path().string() + "/trainer_state.json"))
      if (best.empty() || name > fs::path(best).filename().string()) best = e.path().string();
  }
  return best;
}

// Keys a resumed run may change: how long it trains and how often it logs, validates and checkpoints.
static const std::vector<std::string> kResumableKeys = {"max_steps", "log_every", "eval_every", "checkpoint_every", "keep_checkpoints"};

TrainResult train_sft(const SftConfig& cfg, const TrainOptions& opt) {
  if (opt.out_dir.empty()) fail("train_sft needs an output directory");
  // Data parallel (trainer/distributed.h): the ranks torchrun's variables describe (none: one process). Every
  // rank runs this same loop on the same global steps; rank 0 alone writes the run directory.
  ProcessGroup group(dist_env_from_environment());
  const bool main_rank = group.is_main();
  if (main_rank) guard_run_dir(opt.out_dir, to_json(cfg), opt.resume, opt.force, kResumableKeys);
  make_dirs(opt.out_dir);
  if (main_rank) write_file_atomic(opt.out_dir + "/config.json", to_json(cfg).dump(2) + "\n");
  if (main_rank && cfg.bf16_autocast && !model::cpu_has_fast_bf16())
    std::fprintf(stderr, "sft: bf16_autocast %s\n", model::bf16_autocast_description(true).c_str());
  torch::manual_seed(cfg.seed);

  // Model and data.
  const model::Tokenizer tok = load_tokenizer(cfg);
  model::CausalLM net = build_model(cfg, tok);
  const std::vector<PackedEpisode> train = load_packed_episodes(cfg.train_data, cfg.chat_template, tok, cfg.max_seq_len);
  std::vector<PackedEpisode> val;
  if (!cfg.val_data.empty()) val = load_packed_episodes(cfg.val_data, cfg.chat_template, tok, cfg.max_seq_len);
  if (val.size() > static_cast<size_t>(cfg.val_max_episodes)) val.resize(cfg.val_max_episodes);
  TrainResult result;
  result.train_episodes = train.size();
  result.val_episodes = val.size();
  for (const auto& e : train) result.truncated_episodes += e.truncated;

  const std::vector<torch::Tensor> params = trainable_parameters(net);
  torch::optim::AdamW optim = make_optimizer(cfg, params);
  TrainerState st;
  if (opt.resume) {
    if (latest_checkpoint(opt.out_dir).empty())
      fail(Location{opt.out_dir}, "no checkpoint to resume from", "start the run without --resume");
    st = restore_newest_checkpoint(opt.out_dir, [&](const std::string& dir) { return restore_checkpoint(dir, params, optim); });
  }
  if (group.broadcast_from_main(st.step) != st.step)
    fail(Location{opt.out_dir}, "rank " + std::to_string(group.rank()) + " resumed at step " + std::to_string(st.step) +
                                    ", rank 0 at another", "all ranks must see the same run directory");
  {
    std::vector<torch::Tensor> start(params.begin(), params.end());
    group.broadcast_from_main(start);  // every rank starts from rank 0's weights
  }
  std::vector<size_t> order = epoch_order(train.size(), cfg.seed, st.pos.epoch);
  std::optional<MetricsLog> metrics;  // rank 0 only
  if (main_rank) metrics.emplace(opt.out_dir + "/metrics.jsonl", st.step);
  std::optional<ProgressBar> bar;
  if (main_rank) bar.emplace("sft", cfg.max_steps);
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = process_cpu_seconds();
  int64_t tokens_seen = 0;
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  auto validate = [&] {
    if (val.empty()) return;
    st.val_loss = validation_loss(net, val, cfg.bf16_autocast, group);
    if (metrics) metrics->write({{"step", st.step}, {"val_loss", st.val_loss}});
  };

  // The loop: step, log, validate, checkpoint.
  while (st.step < cfg.max_steps) {
    const double lr = lr_at(cfg, st.step);
    set_lr(optim, lr);
    const auto batches = next_step_batches(cfg, train.size(), st.pos, order);
    const double n_targets = static_cast<double>(std::max<size_t>(1, loss_tokens(train, batches)));
    optim.zero_grad();
    double loss = 0, step_tokens = 0;
    for (size_t i = group.rank(); i < batches.size(); i += group.world_size()) {  // this rank's share of the step
      auto [sum, tokens] = batch_loss_sum(net, train, batches[i], cfg.bf16_autocast);
      const torch::Tensor l = sum / n_targets;  // token-weighted mean over the whole accumulated (global) step
      l.backward();
      loss += l.item<double>();
      step_tokens += static_cast<double>(tokens);
    }
    if (group.active()) {  // the sums over the ranks are the one-process step: same gradients, same loss
      std::vector<torch::Tensor> grads;
      for (const auto& p : params) {
        if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
        grads.push_back(p.grad());
      }
      group.all_reduce_sum(grads);
      const std::vector<double> totals = group.all_reduce_sum({loss, step_tokens});
      loss = totals[0];
      step_tokens = totals[1];
    }
    tokens_seen += static_cast<int64_t>(step_tokens);
    if (!finite(loss))
      fail("training loss is " + std::to_string(loss) + " at step " + std::to_string(st.step + 1),
           "lower lr, keep grad_clip on, or resume from the last checkpoint");
    const double grad_norm = cfg.grad_clip > 0 ? torch::nn::utils::clip_grad_norm_(params, cfg.grad_clip)
                                               : torch::nn::utils::clip_grad_norm_(params, 1e30);
    if (!finite(grad_norm))
      fail("gradient norm is " + std::to_string(grad_norm) + " at step " + std::to_string(st.step + 1),
           "lower lr or resume from the last checkpoint");
    optim.step();
    ++st.step;
    st.last_loss = loss;

    if (metrics && (st.step % cfg.log_every == 0 || st.step == cfg.max_steps))
      metrics->write({{"step", st.step}, {"loss", loss}, {"lr", lr}, {"grad_norm", grad_norm},
                     {"tokens_per_s", tokens_seen / std::max(1e-9, elapsed())}, {"elapsed_s", elapsed()},
                     {"epoch", st.pos.epoch}});
    if (cfg.eval_every > 0 && st.step % cfg.eval_every == 0 && st.step < cfg.max_steps) validate();
    if (bar) bar->update(st.step, "loss " + text::fmt_num(loss, 4) + " lr " + text::fmt_num(lr, 3));
    if (main_rank && cfg.checkpoint_every > 0 && st.step % cfg.checkpoint_every == 0 && st.step < cfg.max_steps)
      save_checkpoint(opt.out_dir, cfg, st, net, params, optim, tok);
    if (opt.stop_after_step > 0 && st.step == opt.stop_after_step && st.step < cfg.max_steps) {
      result.stopped_early = true;
      break;
    }
  }

  // Save.
  if (!result.stopped_early) {
    validate();
    if (main_rank) save_checkpoint(opt.out_dir, cfg, st, net, params, optim, tok);
    if (opt.save_final) {
      if (main_rank) save_model_files(net, cfg, tok, opt.out_dir, /*merged_model=*/true);
      result.model_dir = opt.out_dir + "/model";
    }
  }
  if (bar) bar->finish("loss " + text::fmt_num(st.last_loss, 4));
  result.steps = st.step;
  result.last_loss = st.last_loss;
  result.val_loss = st.val_loss;
  result.wall_s = elapsed();
  result.cpu_s = process_cpu_seconds() - cpu0;
  result.tokens_per_s = tokens_seen / std::max(1e-9, result.wall_s);
  return result;
}

}  // namespace russ::trainer
