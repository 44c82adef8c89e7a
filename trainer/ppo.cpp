// The PPO loop (see ppo.h). train_ppo() is the algorithm; the helpers above it are the plumbing.
#include "trainer/ppo.h"

#include <algorithm>
#include <cstdio>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "common/text.h"
#include "guidelines/handbook.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "rollout/rollout.h"
#include "trainer/run_files.h"
#include "trainer/sft.h"

namespace russ::trainer {

namespace fs = std::filesystem;
using nlohmann::json;
using rollout::Sample;

// ---- the algorithm's pieces -------------------------------------------------------------------------------

torch::Tensor masked_mean(const torch::Tensor& x, const torch::Tensor& mask) { return (x * mask).sum() / mask.sum(); }

torch::Tensor masked_var(const torch::Tensor& x, const torch::Tensor& mask) {
  const double n = mask.sum().item<double>();
  if (n < 2) fail("masked variance over " + std::to_string(static_cast<int>(n)) + " tokens", "a PPO batch needs at least two response tokens");
  const torch::Tensor centred = x - masked_mean(x, mask);
  return masked_mean(centred * centred, mask) * (n / (n - 1));
}

torch::Tensor masked_whiten(const torch::Tensor& x, const torch::Tensor& mask, bool shift_mean) {
  const torch::Tensor mean = masked_mean(x, mask);
  torch::Tensor w = (x - mean) * torch::rsqrt(masked_var(x, mask) + 1e-8);
  if (!shift_mean) w = w + mean;
  return w * mask;
}

torch::Tensor kl_per_token(const torch::Tensor& logp, const torch::Tensor& ref, const torch::Tensor& mask,
                           const std::string& estimator) {
  const torch::Tensor logr = ref - logp;
  if (estimator == "k1") return -logr * mask;
  if (estimator == "k3") return (torch::exp(logr) - 1 - logr) * mask;
  fail("unknown KL estimator '" + estimator + "'", "use k1 or k3");
}

torch::Tensor shaped_rewards(const torch::Tensor& kl, const torch::Tensor& scores, const torch::Tensor& mask, double kl_coef) {
  torch::Tensor r = -kl_coef * kl * mask;
  const torch::Tensor last = (mask.sum(1) - 1).to(torch::kInt64).clamp_min(0);  // index of the last response token
  return r.scatter_add(1, last.unsqueeze(1), scores.to(r.scalar_type()).unsqueeze(1));
}

std::pair<torch::Tensor, torch::Tensor> gae(const torch::Tensor& rewards, const torch::Tensor& values,
                                            const torch::Tensor& mask, double gamma, double lam) {
  const int64_t T = rewards.size(1);
  const torch::Tensor r = rewards * mask, v = values * mask;
  std::vector<torch::Tensor> adv(T);
  torch::Tensor last = torch::zeros({rewards.size(0)}, rewards.options());
  for (int64_t t = T - 1; t >= 0; --t) {
    const torch::Tensor next_v = t + 1 < T ? v.select(1, t + 1) : torch::zeros_like(last);  // 0 past each row's end
    const torch::Tensor delta = r.select(1, t) + gamma * next_v - v.select(1, t);
    last = (delta + gamma * lam * last) * mask.select(1, t);
    adv[t] = last;
  }
  const torch::Tensor a = torch::stack(adv, 1);
  return {a, (a + v) * mask};
}

torch::Tensor group_advantages(const torch::Tensor& rewards, const torch::Tensor& scores, const torch::Tensor& mask,
                               int group, double gamma) {
  const int64_t N = rewards.size(0), T = rewards.size(1);
  if (group < 2 || N % group != 0)
    fail("group advantage over " + std::to_string(N) + " rows in groups of " + std::to_string(group),
         "rows must come in whole groups of at least two responses to one context");
  const torch::Tensor r = rewards * mask;
  std::vector<torch::Tensor> to_go(static_cast<size_t>(T));
  torch::Tensor acc = torch::zeros({N}, rewards.options());
  for (int64_t t = T - 1; t >= 0; --t) {
    acc = r.select(1, t) + gamma * acc;
    to_go[static_cast<size_t>(t)] = acc;
  }
  const torch::Tensor g = scores.to(rewards.scalar_type()).view({N / group, group});
  const torch::Tensor others = (g.sum(1, true) - g) / static_cast<double>(group - 1);  // leave-one-out baseline
  return (torch::stack(to_go, 1) - others.reshape({N, 1})) * mask;
}

torch::Tensor policy_loss_weights(const torch::Tensor& choice, const std::string& aggregation, int64_t rows, double tokens) {
  if (aggregation == "token_mean") return choice / tokens;
  if (aggregation == "sequence_mean") return choice / (choice.sum(1, true).clamp_min(1.0) * static_cast<double>(rows));
  fail("unknown loss aggregation '" + aggregation + "'", "use token_mean or sequence_mean");
}

std::vector<bool> informative_groups(const std::vector<double>& scores, int group) {
  if (group < 1 || scores.size() % static_cast<size_t>(group) != 0) fail("informative_groups: scores are not whole groups");
  std::vector<bool> out(scores.size() / static_cast<size_t>(group), false);
  for (size_t g = 0; g < out.size(); ++g)
    for (size_t k = 1; k < static_cast<size_t>(group); ++k)
      if (scores[g * group + k] != scores[g * group]) out[g] = true;
  return out;
}

namespace {
// Two-sided 97.5 % quantile of Student's t with df degrees of freedom (Cornish-Fisher expansion around the normal
// quantile; within 0.01 of the exact value for df >= 4 and 0.001 for df >= 10).
double t_quantile_975(double df) {
  const double z = 1.959963984540054, z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * df) + (5 * z5 + 16 * z3 + 3 * z) / (96 * df * df) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * df * df * df);
}
}  // namespace

PairedComparison paired_comparison(const std::vector<double>& before, const std::vector<double>& after) {
  if (before.size() != after.size() || before.size() < 2)
    fail("paired comparison of " + std::to_string(before.size()) + " and " + std::to_string(after.size()) + " values",
         "both sides need the same contexts, at least two");
  PairedComparison c;
  c.n = static_cast<int>(before.size());
  std::vector<double> d(before.size());
  for (size_t i = 0; i < d.size(); ++i) {
    d[i] = after[i] - before[i];
    c.before += before[i] / c.n;
    c.after += after[i] / c.n;
    c.delta += d[i] / c.n;
    if (d[i] > 1e-12) ++c.improved;
    else if (d[i] < -1e-12) ++c.worsened;
    else ++c.ties;
  }
  double ss = 0;
  for (double x : d) ss += (x - c.delta) * (x - c.delta);
  c.se = std::sqrt(ss / (c.n - 1) / c.n);
  const double t = t_quantile_975(c.n - 1);
  c.lo = c.delta - t * c.se;
  c.hi = c.delta + t * c.se;
  // Exact sign test: P(X <= min(k, m - k)) doubled, X ~ Binomial(m, 1/2) over the m contexts that changed.
  const int m = c.improved + c.worsened, k = std::min(c.improved, c.worsened);
  double p = 0;
  for (int i = 0; i <= k && m > 0; ++i)
    p += std::exp(std::lgamma(m + 1.0) - std::lgamma(i + 1.0) - std::lgamma(m - i + 1.0) - m * std::log(2.0));
  c.sign_p = m > 0 ? std::min(1.0, 2 * p) : 1.0;
  return c;
}

void AdaptiveKlController::update(double current_kl, int n_steps) {
  const double err = std::clamp(current_kl / target - 1.0, -0.2, 0.2);
  value *= 1.0 + err * static_cast<double>(n_steps) / horizon;
}

namespace {

// ---- model -----------------------------------------------------------------------------------------------

struct Policy {
  model::CausalLM net{nullptr};
  rollout::ValueHead head{nullptr};
  std::vector<torch::Tensor> lora, head_params;
  std::vector<torch::Tensor> trainable() const {
    std::vector<torch::Tensor> all = lora;
    all.insert(all.end(), head_params.begin(), head_params.end());
    return all;
  }
};

Policy build_policy(const PpoConfig& cfg) {
  Policy p;
  p.net = model::load_pretrained(cfg.policy_model, {"cpu", "float32"});
  if (p.net->has_lora()) fail(Location{cfg.policy_model}, "the policy model already has an adapter", "start PPO from a merged model (RUN/sft/model)");
  torch::manual_seed(cfg.seed);
  p.net->add_lora(cfg.lora);
  p.net->train();
  p.head = rollout::ValueHead(p.net->config().hidden_size);
  p.lora = p.net->lora_parameters();
  for (const auto& t : p.head->parameters()) p.head_params.push_back(t);
  return p;
}

torch::optim::AdamW make_optimizer(const PpoConfig& cfg, const Policy& p) {
  auto options = [&](double lr) {
    return std::make_unique<torch::optim::AdamWOptions>(
        torch::optim::AdamWOptions(lr).betas({cfg.beta1, cfg.beta2}).eps(cfg.eps).weight_decay(cfg.weight_decay));
  };
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(p.lora, options(cfg.lr));
  groups.emplace_back(p.head_params, options(cfg.value_lr));
  return torch::optim::AdamW(groups, torch::optim::AdamWOptions(cfg.lr));
}

// Learning-rate factor at optimiser step `step` (0-based): linear warmup, then linear decay to 0 or constant.
double lr_factor(const PpoConfig& cfg, int step) {
  if (step < cfg.warmup_steps) return static_cast<double>(step + 1) / static_cast<double>(cfg.warmup_steps + 1);
  if (cfg.lr_schedule == "constant") return 1.0;
  const int decay = std::max(1, cfg.max_steps - cfg.warmup_steps);
  return std::max(0.0, 1.0 - static_cast<double>(step - cfg.warmup_steps) / decay);
}

void set_lrs(torch::optim::AdamW& optim, const PpoConfig& cfg, double factor) {
  auto& groups = optim.param_groups();
  static_cast<torch::optim::AdamWOptions&>(groups[0].options()).lr(cfg.lr * factor);
  static_cast<torch::optim::AdamWOptions&>(groups[1].options()).lr(cfg.value_lr * factor);
}

// ---- batch tensors -----------------------------------------------------------------------------------------

// The rollout as right-padded [N, T] tensors over response tokens.
struct Experience {
  torch::Tensor mask;    // response tokens
  torch::Tensor choice;  // response tokens where the grammar allowed more than one token (= mask when unconstrained)
  torch::Tensor logprobs, ref_logprobs, values, scores, kl, rewards, advantages, returns;
};

torch::Tensor padded(const std::vector<Sample>& s, int64_t T, const std::vector<float> Sample::*field) {
  torch::Tensor out = torch::zeros({static_cast<int64_t>(s.size()), T});
  for (size_t i = 0; i < s.size(); ++i) {
    const auto& v = s[i].*field;
    if (!v.empty()) out[static_cast<int64_t>(i)].narrow(0, 0, static_cast<int64_t>(v.size())).copy_(torch::tensor(v));
  }
  return out;
}

Experience make_experience(const PpoConfig& cfg, const std::vector<Sample>& samples, double kl_coef) {
  int64_t T = 0;
  for (const auto& s : samples) T = std::max<int64_t>(T, static_cast<int64_t>(s.response.size()));
  Experience e;
  const int64_t N = static_cast<int64_t>(samples.size());
  e.mask = torch::zeros({N, T});
  std::vector<float> choice(static_cast<size_t>(N * T), 0.f);
  std::vector<float> scores(N);
  for (int64_t i = 0; i < N; ++i) {
    e.mask[i].narrow(0, 0, static_cast<int64_t>(samples[i].response.size())).fill_(1.f);
    for (size_t j = 0; j < samples[i].response.size(); ++j)
      choice[i * T + j] = samples[i].allowed_count.empty() || samples[i].allowed_count[j] > 1 ? 1.f : 0.f;
    scores[i] = static_cast<float>(samples[i].score - (!samples[i].eos ? cfg.missing_eos_penalty : 0.0));
  }
  e.scores = torch::tensor(scores);
  e.choice = torch::tensor(choice).view({N, T});
  if (e.choice.sum().item<double>() < 2) e.choice = e.mask;  // (almost) every token forced: whiten over all
  e.logprobs = padded(samples, T, &Sample::logprobs);
  e.ref_logprobs = padded(samples, T, &Sample::ref_logprobs);
  e.values = padded(samples, T, &Sample::values);
  e.kl = kl_per_token(e.logprobs, e.ref_logprobs, e.mask, cfg.kl_estimator);
  e.rewards = shaped_rewards(e.kl, e.scores, e.mask, kl_coef);
  if (cfg.whiten_rewards) e.rewards = masked_whiten(e.rewards, e.mask, /*shift_mean=*/false);
  std::tie(e.advantages, e.returns) = gae(e.rewards, e.values, e.mask, cfg.gamma, cfg.lam);
  if (cfg.advantage == "group") e.advantages = group_advantages(e.rewards, e.scores, e.mask, cfg.samples_per_context, cfg.gamma);
  // Whitened over the tokens the policy chose: forced tokens carry no policy gradient, and their advantages
  // (which the value targets do not use) would only shift the statistics.
  e.advantages = masked_whiten(e.advantages, e.choice) * e.mask;
  return e;
}

// Sums over the response tokens of one PPO update (all epochs and minibatches), for the TRL metrics.
struct UpdateStats {
  double tokens = 0, choice_tokens = 0, pg_loss = 0, vf_loss = 0, clipfrac = 0, vf_clipfrac = 0, approxkl = 0, entropy = 0, ratio = 0,
         ratio_sq = 0;
  int minibatches = 0;
  double pg_loss_sum_mb = 0, vf_loss_sum_mb = 0;  // per-minibatch means, summed
};

// ---- evaluation ----------------------------------------------------------------------------------------------

// The rollout's sampling settings from the config (temperature, grammar, batching); callers set the seed.
rollout::RolloutOptions sampling_options(const PpoConfig& cfg) {
  rollout::RolloutOptions ro;
  ro.max_new_tokens = cfg.max_new_tokens;
  ro.temperature = cfg.temperature;
  ro.top_k = cfg.top_k;
  ro.top_p = cfg.top_p;
  ro.constrained = cfg.constrained;
  ro.max_think_chars = cfg.max_think_chars;
  ro.generation_batch = cfg.generation_batch;
  ro.record_allowed = cfg.constrained_logprobs;
  ro.sorted_keys = cfg.sorted_keys;
  ro.context_enum_keys = cfg.context_enums;
  ro.one_step_values = cfg.one_step_values;
  return ro;
}

json evaluate(rollout::Sampler& sampler, const std::vector<rollout::StepContext>& val, const PpoConfig& cfg) {
  rollout::RolloutOptions ro;
  ro.max_new_tokens = cfg.max_new_tokens;
  ro.temperature = 0.0;  // greedy, as evaluation runs the policy
  ro.constrained = cfg.constrained;
  ro.max_think_chars = cfg.max_think_chars;
  ro.generation_batch = cfg.generation_batch;
  ro.record_allowed = false;
  ro.sorted_keys = cfg.sorted_keys;
  ro.context_enum_keys = cfg.context_enums;
  ro.one_step_values = cfg.one_step_values;
  const std::vector<Sample> s = sampler.sample_steps(val, ro);
  double score = 0, valid = 0, match = 0;
  for (const auto& x : s) {
    score += x.score;
    valid += x.breakdown.valid;
    match += x.breakdown.tool_match;
  }
  const double n = std::max<double>(1, static_cast<double>(s.size()));
  return {{"eval/scores", score / n}, {"eval/valid_frac", valid / n}, {"eval/tool_match_frac", match / n},
          {"eval/contexts", s.size()}};
}

// ---- the training-reward probe -------------------------------------------------------------------------------

// probe_samples responses per probe context, sampled as the rollout samples (temperature, grammar) with the fixed
// sampler seed probe_seed, so two policies are compared on the same contexts with the same random numbers.
struct ProbeResult {
  json file;                  // what probe-step-N.json holds
  std::vector<double> means;  // per context
  double mean = 0, valid = 0, match = 0;
};

json probe_settings(const PpoConfig& cfg) {
  return {{"policy_model", cfg.policy_model}, {"train_data", cfg.train_data}, {"probe_contexts", cfg.probe_contexts},
          {"probe_samples", cfg.probe_samples}, {"probe_seed", static_cast<int64_t>(cfg.probe_seed)},
          {"temperature", cfg.temperature}, {"max_new_tokens", cfg.max_new_tokens}, {"constrained", cfg.constrained},
          {"max_think_chars", cfg.max_think_chars}, {"generation_batch", cfg.generation_batch}, {"sorted_keys", cfg.sorted_keys},
          {"context_enums", cfg.context_enums}, {"one_step_values", cfg.one_step_values}};
}

ProbeResult means_of(json file) {
  ProbeResult r;
  for (const auto& c : file["contexts"]) {
    double m = 0;
    for (const auto& x : c["scores"]) m += x.get<double>();
    r.means.push_back(m / static_cast<double>(std::max<size_t>(1, c["scores"].size())));
  }
  r.mean = file.value("mean", 0.0);
  r.valid = file.value("valid_frac", 0.0);
  r.match = file.value("tool_match_frac", 0.0);
  r.file = std::move(file);
  return r;
}

ProbeResult run_probe(rollout::Sampler& sampler, const std::vector<rollout::StepContext>& probe, const PpoConfig& cfg, int step) {
  rollout::RolloutOptions ro = sampling_options(cfg);
  ro.record_allowed = false;
  ro.seed = cfg.probe_seed;
  std::vector<rollout::StepContext> batch;
  for (const auto& c : probe)
    for (int k = 0; k < cfg.probe_samples; ++k) batch.push_back(c);
  const std::vector<Sample> s = sampler.sample_steps(batch, ro);
  json file = probe_settings(cfg);
  file["step"] = step;
  json ctx = json::array();
  double sum = 0, valid = 0, match = 0;
  for (size_t i = 0; i < probe.size(); ++i) {
    json scores = json::array();
    for (int k = 0; k < cfg.probe_samples; ++k) {
      const Sample& x = s[i * static_cast<size_t>(cfg.probe_samples) + static_cast<size_t>(k)];
      scores.push_back(x.score);
      sum += x.score;
      valid += x.breakdown.valid;
      match += x.breakdown.tool_match;
    }
    ctx.push_back({{"id", probe[i].id}, {"scores", scores}});
  }
  const double n = static_cast<double>(std::max<size_t>(1, s.size()));
  file["contexts"] = ctx;
  file["mean"] = sum / n;
  file["valid_frac"] = valid / n;
  file["tool_match_frac"] = match / n;
  return means_of(std::move(file));
}

std::string probe_path(const std::string& run_dir, int step) { return run_dir + "/probe-" + step_dir_name(step) + ".json"; }

// The step-0 probe already in the run directory (a resumed run, or one copied there from a run of the same starting
// policy and probe settings), or an empty result when there is none or its settings differ.
ProbeResult existing_probe(const std::string& run_dir, const PpoConfig& cfg, const std::vector<rollout::StepContext>& probe) {
  const std::string path = probe_path(run_dir, 0);
  if (!fs::exists(path)) return {};
  json file = json::parse(read_file(path));
  const json settings = probe_settings(cfg);
  for (const auto& [k, v] : settings.items())
    if (!file.contains(k) || file[k] != v) return {};
  if (!file.contains("contexts") || file["contexts"].size() != probe.size()) return {};
  for (size_t i = 0; i < probe.size(); ++i)
    if (file["contexts"][i].value("id", std::string()) != probe[i].id) return {};
  return means_of(std::move(file));
}

// ---- checkpoints -------------------------------------------------------------------------------------------

struct State {
  int step = 0;
  int64_t epoch = 0, cursor = 0;  // step mode: position in the contexts' epoch permutation
  double kl_coef = 0;
  double eval_score = -1;
};

void save_head(rollout::ValueHead& head, const std::string& path) {
  model::save_safetensors(path, {{"v_head.summary.weight", head->summary->weight.detach()},
                                 {"v_head.summary.bias", head->summary->bias.detach()}});
}

void save_checkpoint(const std::string& run_dir, const PpoConfig& cfg, const State& st, Policy& p, torch::optim::AdamW& optim) {
  const std::string tmp = begin_checkpoint(run_dir, st.step);
  torch::save(p.trainable(), tmp + "/trainable.pt");
  torch::save(optim, tmp + "/optimizer.pt");
  save_rng_state(tmp + "/rng.pt");
  model::save_peft_adapter(p.net, tmp + "/adapter", cfg.policy_model);
  save_head(p.head, tmp + "/value_head.safetensors");
  write_file_atomic(tmp + "/config.json", to_json(cfg).dump(2) + "\n");
  const json state = {{"step", st.step},       {"epoch", st.epoch},           {"cursor", st.cursor},
                      {"kl_coef", st.kl_coef}, {"eval_score", st.eval_score}, {"format", "russ-ppo-checkpoint-v1"}};
  write_file_atomic(tmp + "/trainer_state.json", state.dump(2) + "\n");  // written last: marks the checkpoint complete
  publish_checkpoint(run_dir, st.step, cfg.keep_checkpoints);
}

State restore_checkpoint(const std::string& dir, Policy& p, torch::optim::AdamW& optim) {
  const json j = json::parse(read_file(dir + "/trainer_state.json"));
  if (j.value("format", "") != "russ-ppo-checkpoint-v1") fail(Location{dir}, "not a PPO checkpoint");
  State st;
  st.step = j.at("step").get<int>();
  st.epoch = j.at("epoch").get<int64_t>();
  st.cursor = j.at("cursor").get<int64_t>();
  st.kl_coef = j.at("kl_coef").get<double>();
  st.eval_score = j.at("eval_score").get<double>();
  restore_training_state(dir, p.trainable(), optim, "policy");
  return st;
}

void check_finite(double x, const std::string& what, int step) {
  if (!std::isfinite(x))
    fail(what + " is " + std::to_string(x) + " at PPO step " + std::to_string(step),
         "lower lr / value_lr, keep grad_clip on, or resume from the last checkpoint");
}

// The update direction check (PpoConfig::log_update_direction): how the summed log-probability of each response's
// chosen tokens moved in the update (new − old, both under the update's kernels), averaged separately over the
// responses whose mean advantage over those tokens was positive and negative.
json update_direction(Policy& p, const std::vector<Sample>& samples, const Experience& ex, const PpoConfig& cfg) {
  torch::AutoGradMode same_kernels_as_training(true);  // as rollout::score_samples: the old log-probs' kernels
  double pos = 0, neg = 0;
  int n_pos = 0, n_neg = 0;
  const size_t step = static_cast<size_t>(std::max(1, cfg.micro_batch));
  for (size_t start = 0; start < samples.size(); start += step) {
    std::vector<size_t> rows;
    for (size_t i = start; i < std::min(samples.size(), start + step); ++i) rows.push_back(i);
    const rollout::TokenBatch b = rollout::make_batch(samples, rows, p.net->config().vocab_size);
    const rollout::ForwardOut f = rollout::forward_batch(p.net, nullptr, b, cfg.temperature, cfg.bf16_autocast, false);
    const torch::Tensor idx = torch::tensor(std::vector<int64_t>(rows.begin(), rows.end()));
    const int64_t T = b.mask.size(1);
    auto take = [&](const torch::Tensor& x) { return x.index_select(0, idx).narrow(1, 0, T); };
    const torch::Tensor choice = take(ex.choice);
    const torch::Tensor d = ((f.logprobs.detach() - take(ex.logprobs)) * choice).sum(1);
    const torch::Tensor a = (take(ex.advantages) * choice).sum(1) / choice.sum(1).clamp_min(1.0);
    for (int64_t k = 0; k < static_cast<int64_t>(rows.size()); ++k) {
      const double ak = a[k].item<double>(), dk = d[k].item<double>();
      if (ak > 0) {
        pos += dk;
        ++n_pos;
      } else if (ak < 0) {
        neg += dk;
        ++n_neg;
      }
    }
  }
  return {{"update/dlogp_pos", n_pos ? pos / n_pos : 0.0}, {"update/dlogp_neg", n_neg ? neg / n_neg : 0.0},
          {"update/n_pos", n_pos}, {"update/n_neg", n_neg}};
}

}  // namespace

PpoResult train_ppo(const PpoConfig& cfg, const PpoOptions& opt) {
  if (opt.out_dir.empty()) fail("train_ppo needs an output directory");
  guard_run_dir(opt.out_dir, to_json(cfg), opt.resume, opt.force,
                {"max_steps", "log_every", "eval_every", "checkpoint_every", "keep_checkpoints"});
  make_dirs(opt.out_dir);
  write_file_atomic(opt.out_dir + "/config.json", to_json(cfg).dump(2) + "\n");
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  // Policy (SFT model + fresh LoRA, reference = adapter off), value head, tokenizer, catalog, contexts.
  const model::Tokenizer tok = model::load_tokenizer_for(cfg.policy_model);  // RUN/sft/model's tokenizer
  Policy policy = build_policy(cfg);
  const std::string hb_dir = cfg.handbook.empty() ? opt.handbook_dir : cfg.handbook;
  if (hb_dir.empty()) fail("no handbook", "set handbook in the PPO config or pass --handbook");
  const Handbook hb = Handbook::load(hb_dir);
  for (const std::string& k : model::unknown_argument_keys(hb.catalog.openai_tools(), cfg.context_enums))
    fail("PPO config: context_enums names '" + k + "', no argument of any tool in " + hb_dir + "/tools.json",
         "name tool arguments such as organ, start, end (or [] for the catalog's schemas alone)");
  const ChatTemplate tmpl(cfg.chat_template, hb.catalog.openai_tools());
  rollout::Sampler sampler(policy.net, tok, tmpl, hb.catalog);
  PpoResult result;
  std::vector<rollout::StepContext> contexts, val;
  std::vector<rollout::Sampler::EpisodeSpec> episode_pool;
  if (cfg.mode == "step") {
    contexts = rollout::load_step_contexts(cfg.train_data, cfg.chat_template, tok, cfg.max_prompt_tokens, &result.skipped_contexts);
    result.contexts = contexts.size();
  } else {
    if (cfg.guidelines.empty())
      for (const Guideline* g : hb.split("train")) episode_pool.push_back({g, 0});
    else
      for (const auto& id : cfg.guidelines) episode_pool.push_back({&hb.get(id), 0});
    result.contexts = episode_pool.size();
  }
  if (!cfg.val_data.empty()) {
    val = rollout::load_step_contexts(cfg.val_data, cfg.chat_template, tok, cfg.max_prompt_tokens);
    if (val.size() > static_cast<size_t>(cfg.eval_contexts)) val.resize(cfg.eval_contexts);
  }

  torch::optim::AdamW optim = make_optimizer(cfg, policy);
  State st;
  st.kl_coef = cfg.kl_coef;
  if (opt.resume) {
    if (latest_checkpoint(opt.out_dir).empty())
      fail(Location{opt.out_dir}, "no checkpoint to resume from", "start the run without --resume");
    st = restore_newest_checkpoint(opt.out_dir, [&](const std::string& dir) { return restore_checkpoint(dir, policy, optim); });
  }
  AdaptiveKlController kl_ctl{st.kl_coef, cfg.kl_target, cfg.kl_horizon};
  std::vector<size_t> order = epoch_order(contexts.size(), cfg.seed, st.epoch);
  MetricsLog metrics(opt.out_dir + "/metrics.jsonl", st.step);
  if (cfg.bf16_autocast && !model::cpu_has_fast_bf16())
    std::fprintf(stderr, "ppo: bf16_autocast %s\n", model::bf16_autocast_description(true).c_str());
  ProgressBar bar("ppo", cfg.max_steps);
  double gen_tokens = 0, rollout_s = 0;
  const int first_step = st.step;
  auto run_eval = [&] {
    if (val.empty()) return;
    json j = evaluate(sampler, val, cfg);
    st.eval_score = j["eval/scores"].get<double>();
    j["step"] = st.step;
    metrics.write(j);
  };

  // Greedy validation score of the starting policy (adapter at zero = the SFT model), so the run's metrics show
  // what PPO changed, not only where it ended.
  if (st.step == 0) run_eval();

  // The training-reward probe of the starting policy (see PpoConfig::probe_contexts).
  std::vector<rollout::StepContext> probe;
  if (cfg.probe_contexts > 0) {
    const std::vector<size_t> pick = epoch_order(contexts.size(), cfg.probe_seed, 0);
    for (size_t i = 0; i < std::min(pick.size(), static_cast<size_t>(cfg.probe_contexts)); ++i) probe.push_back(contexts[pick[i]]);
  }
  auto log_probe = [&](const ProbeResult& p, double wall_s, bool reused) {
    json j = {{"step", st.step}, {"probe/scores", p.mean}, {"probe/valid_frac", p.valid}, {"probe/tool_match_frac", p.match},
              {"probe/contexts", probe.size()}, {"probe/samples", cfg.probe_samples}, {"time/probe", wall_s}};
    if (reused) j["probe/reused"] = true;
    metrics.write(j);
  };
  ProbeResult probe_start;
  if (!probe.empty()) {
    probe_start = existing_probe(opt.out_dir, cfg, probe);
    if (probe_start.means.empty() && st.step == 0) {
      const auto t0 = std::chrono::steady_clock::now();
      probe_start = run_probe(sampler, probe, cfg, 0);
      write_file_atomic(probe_path(opt.out_dir, 0), probe_start.file.dump(1));
      log_probe(probe_start, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), false);
    } else if (st.step == 0) {
      log_probe(probe_start, 0, true);
    }
    if (!probe_start.means.empty()) result.probe_before = probe_start.mean;
  }

  // The loop: rollout, score, advantages, PPO epochs, KL controller, log, evaluate, checkpoint.
  while (st.step < cfg.max_steps) {
    const auto t_step = std::chrono::steady_clock::now();
    const double lr_f = lr_factor(cfg, st.step);
    set_lrs(optim, cfg, lr_f);

    // 1. Rollout with the current policy (sampler stream fixed by (seed, step), so a resumed run repeats it).
    rollout::RolloutOptions ro = sampling_options(cfg);
    ro.seed = cfg.seed * 1000003ull + static_cast<uint64_t>(st.step);
    std::vector<Sample> samples;
    rollout::Sampler::EpisodeStats ep_stats;
    const int G = cfg.samples_per_context;
    double sampled_sum = 0;
    int sampled_n = 0, groups_seen = 0, uniform_seen = 0, rounds = 0;
    if (cfg.mode == "step") {
      // batch_size / G contexts, each sampled G times (a group); with skip_uniform_groups only groups whose scores
      // differ are kept, and further rounds draw new contexts until the batch is full or max_sampling_rounds is hit.
      std::vector<Sample> last_round;
      while (static_cast<int>(samples.size()) < cfg.batch_size && rounds < cfg.max_sampling_rounds) {
        std::vector<rollout::StepContext> batch;
        for (int i = 0; i < cfg.batch_size / G; ++i) {
          if (st.cursor >= static_cast<int64_t>(contexts.size())) {
            ++st.epoch;
            st.cursor = 0;
            order = epoch_order(contexts.size(), cfg.seed, st.epoch);
          }
          for (int k = 0; k < G; ++k) batch.push_back(contexts[order[st.cursor]]);
          ++st.cursor;
        }
        rollout::RolloutOptions rr = ro;
        rr.seed = ro.seed + 1000000007ull * static_cast<uint64_t>(rounds++);  // round 0: the single-round stream
        std::vector<Sample> part = sampler.sample_steps(batch, rr);
        std::vector<double> part_scores;
        for (const auto& x : part) {
          part_scores.push_back(x.score);
          sampled_sum += x.score;
          ++sampled_n;
        }
        const std::vector<bool> info = informative_groups(part_scores, G);
        groups_seen += static_cast<int>(info.size());
        for (bool b : info) uniform_seen += b ? 0 : 1;
        if (!cfg.skip_uniform_groups) {
          samples = std::move(part);
          break;
        }
        for (size_t g = 0; g < info.size(); ++g)
          if (info[g] && static_cast<int>(samples.size()) + G <= cfg.batch_size)
            for (int k = 0; k < G; ++k) samples.push_back(std::move(part[g * G + static_cast<size_t>(k)]));
        last_round = std::move(part);
      }
      if (samples.empty()) samples = std::move(last_round);  // every group uniform: train on the last round as it is
    } else {
      std::vector<rollout::Sampler::EpisodeSpec> specs;
      for (int k = 0; k < cfg.episodes_per_step; ++k) {
        const int64_t n = static_cast<int64_t>(st.step) * cfg.episodes_per_step + k;
        rollout::Sampler::EpisodeSpec s = episode_pool[static_cast<size_t>(n) % episode_pool.size()];
        s.seed = cfg.seed * 100000ull + static_cast<uint64_t>(n);
        specs.push_back(s);
      }
      samples = sampler.sample_episodes(hb, specs, ro, cfg.max_episode_steps, &ep_stats);
      if (samples.size() > static_cast<size_t>(cfg.batch_size)) samples.resize(cfg.batch_size);
      if (samples.size() < 2) fail("episode rollout at step " + std::to_string(st.step + 1) + " gave " + std::to_string(samples.size()) +
                                   " samples", "raise episodes_per_step");
    }
    {  // no token fitted the grammar: nothing to train on (the whole group goes, so groups stay whole)
      std::vector<Sample> kept;
      for (size_t g0 = 0; g0 < samples.size(); g0 += static_cast<size_t>(G)) {
        bool any_empty = false;
        for (size_t k = g0; k < std::min(samples.size(), g0 + G); ++k) any_empty |= samples[k].response.empty();
        if (!any_empty)
          for (size_t k = g0; k < std::min(samples.size(), g0 + G); ++k) kept.push_back(std::move(samples[k]));
      }
      samples = std::move(kept);
    }
    if (samples.size() < 2) fail("the rollout at PPO step " + std::to_string(st.step + 1) + " gave fewer than 2 responses");
    const double t_rollout = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_step).count();
    double step_tokens = 0;
    for (const auto& s : samples) step_tokens += static_cast<double>(s.response.size());
    gen_tokens += step_tokens;
    rollout_s += t_rollout;

    // 2. Old log-probabilities and values (adapter on), reference log-probabilities (adapter off).
    const auto t_score0 = std::chrono::steady_clock::now();
    rollout::score_samples(policy.net, policy.head, samples, cfg.temperature, cfg.bf16_autocast, cfg.micro_batch);
    const double t_score = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_score0).count();

    // 3. Shaped rewards (per-token KL penalty, score on the last token), GAE, whitened advantages.
    const Experience ex = make_experience(cfg, samples, kl_ctl.value);
    check_finite(ex.advantages.abs().sum().item<double>(), "the advantage sum", st.step + 1);

    // 4. PPO epochs over shuffled minibatches; micro-batches accumulate token-mean losses of a minibatch.
    const auto t_upd0 = std::chrono::steady_clock::now();
    const int64_t N = static_cast<int64_t>(samples.size());
    UpdateStats us;
    double grad_norm = 0;
    for (int epoch = 0; epoch < cfg.num_ppo_epochs; ++epoch) {
      std::vector<size_t> perm = epoch_order(samples.size(), cfg.seed + 7919ull * static_cast<uint64_t>(st.step + 1), epoch);
      for (int mb = 0; mb < cfg.num_mini_batches; ++mb) {
        const int64_t lo = N * mb / cfg.num_mini_batches, hi = N * (mb + 1) / cfg.num_mini_batches;
        std::vector<size_t> rows(perm.begin() + lo, perm.begin() + hi);
        double mb_tokens = 0;
        for (size_t r : rows) mb_tokens += static_cast<double>(samples[r].response.size());
        const torch::Tensor rows_idx = torch::tensor(std::vector<int64_t>(rows.begin(), rows.end()));
        const double mb_choice = std::max(1.0, ex.choice.index_select(0, rows_idx).sum().item<double>());
        optim.zero_grad();
        double mb_pg = 0, mb_vf = 0;
        for (size_t m0 = 0; m0 < rows.size(); m0 += static_cast<size_t>(cfg.micro_batch)) {
          const std::vector<size_t> micro(rows.begin() + m0, rows.begin() + std::min(rows.size(), m0 + cfg.micro_batch));
          const rollout::TokenBatch b = rollout::make_batch(samples, micro, policy.net->config().vocab_size);
          const torch::Tensor idx = torch::tensor(std::vector<int64_t>(micro.begin(), micro.end()));
          const int64_t T = b.mask.size(1);
          auto take = [&](const torch::Tensor& x) { return x.index_select(0, idx).narrow(1, 0, T); };
          const torch::Tensor mask = b.mask, choice = take(ex.choice), old_lp = take(ex.logprobs), old_v = take(ex.values), adv = take(ex.advantages),
                              ret = take(ex.returns);
          const rollout::ForwardOut f = rollout::forward_batch(policy.net, &policy.head, b, cfg.temperature, cfg.bf16_autocast, true,
                                                                cfg.value_grad_into_policy);
          const torch::Tensor log_ratio = (f.logprobs - old_lp) * mask;
          const torch::Tensor ratio = torch::exp(log_ratio);
          const torch::Tensor pg1 = -adv * ratio, pg2 = -adv * torch::clamp(ratio, 1.0 - cfg.cliprange, 1.0 + cfg.cliprange);
          const torch::Tensor pg_sum = (torch::max(pg1, pg2) * choice).sum();
          const torch::Tensor v_clip = old_v + torch::clamp(f.values - old_v, -cfg.cliprange_value, cfg.cliprange_value);
          const torch::Tensor vf1 = (f.values - ret).pow(2), vf2 = (v_clip - ret).pow(2);
          const torch::Tensor vf_sum = 0.5 * (torch::max(vf1, vf2) * mask).sum();
          const torch::Tensor ent_choice = (f.entropy * choice).sum();
          // Policy terms average over the chosen tokens (token_mean) or over each response's chosen tokens and then
          // the minibatch's responses (sequence_mean); the value loss over every response token.
          torch::Tensor pg_loss;
          if (cfg.loss_aggregation == "sequence_mean") {
            const torch::Tensor w = policy_loss_weights(choice, cfg.loss_aggregation, static_cast<int64_t>(rows.size()), mb_choice);
            pg_loss = ((torch::max(pg1, pg2) - cfg.entropy_coef * f.entropy) * w).sum();
          } else {
            pg_loss = (pg_sum - cfg.entropy_coef * ent_choice) / mb_choice;
          }
          const torch::Tensor loss = pg_loss + cfg.vf_coef * vf_sum / mb_tokens;
          check_finite(loss.item<double>(), "the PPO loss", st.step + 1);
          loss.backward();
          torch::NoGradGuard no_grad;
          mb_pg += cfg.loss_aggregation == "sequence_mean" ? pg_loss.item<double>() * mb_choice : pg_sum.item<double>();
          mb_vf += vf_sum.item<double>();
          us.clipfrac += ((pg2 > pg1).to(torch::kFloat32) * choice).sum().item<double>();
          us.vf_clipfrac += ((vf2 > vf1).to(torch::kFloat32) * mask).sum().item<double>();
          us.approxkl += (0.5 * log_ratio.pow(2) * choice).sum().item<double>();
          us.entropy += ent_choice.item<double>();
          us.ratio += (ratio * choice).sum().item<double>();
          us.ratio_sq += (ratio.pow(2) * choice).sum().item<double>();
        }
        us.tokens += mb_tokens;
        us.choice_tokens += mb_choice;
        us.pg_loss_sum_mb += mb_pg / mb_choice;
        us.vf_loss_sum_mb += mb_vf / mb_tokens;
        ++us.minibatches;
        grad_norm = torch::nn::utils::clip_grad_norm_(policy.trainable(), cfg.grad_clip > 0 ? cfg.grad_clip : 1e30);
        check_finite(grad_norm, "the gradient norm", st.step + 1);
        optim.step();
      }
    }
    const double t_update = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_upd0).count();
    const json direction = cfg.log_update_direction ? update_direction(policy, samples, ex, cfg) : json::object();

    // 5. KL controller on the rollout's sequence KL (TRL's objective/kl).
    torch::NoGradGuard no_grad;
    const double seq_kl = ex.kl.sum(1).mean().item<double>();
    const double kl_coef_used = kl_ctl.value;
    if (cfg.adaptive_kl) kl_ctl.update(seq_kl, static_cast<int>(N));
    st.kl_coef = kl_ctl.value;
    ++st.step;

    // 6. Log (TRL names), evaluate, checkpoint.
    const double mean_score = ex.scores.mean().item<double>();
    result.scores.push_back(mean_score);
    check_finite(mean_score, "the mean score", st.step);
    if (st.step % cfg.log_every == 0 || st.step == cfg.max_steps) {
      double dense = 0, valid = 0, match = 0, eos = 0;
      for (const auto& s : samples) {
        dense += s.score;
        valid += s.breakdown.valid;
        match += s.breakdown.tool_match;
        eos += s.eos;
      }
      const double n = static_cast<double>(N);
      const double non_score = (-kl_coef_used * ex.kl).sum(1).mean().item<double>();
      const double ratio_mean = us.ratio / us.choice_tokens;
      const torch::Tensor resid = ex.returns - ex.values;
      const double var_ret = masked_var(ex.returns, ex.mask).item<double>();
      const double step_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_step).count();
      json m = {{"step", st.step},
                {"episode", static_cast<int64_t>(st.step) * cfg.batch_size},
                {"objective/kl", seq_kl},
                {"objective/kl_coef", kl_coef_used},
                {"objective/entropy", (-ex.logprobs * ex.mask).sum(1).mean().item<double>()},
                {"objective/non_score_reward", non_score},
                {"objective/rlhf_reward", non_score + mean_score},
                {"objective/scores", mean_score},
                {"policy/approxkl_avg", us.approxkl / us.choice_tokens},
                {"policy/clipfrac_avg", us.clipfrac / us.choice_tokens},
                {"policy/entropy_avg", us.entropy / us.choice_tokens},
                {"policy/choice_frac", ex.choice.sum().item<double>() / ex.mask.sum().item<double>()},
                {"loss/policy_avg", us.pg_loss_sum_mb / us.minibatches},
                {"loss/value_avg", us.vf_loss_sum_mb / us.minibatches},
                {"val/clipfrac_avg", us.vf_clipfrac / us.tokens},
                {"val/ratio", ratio_mean},
                {"val/ratio_var", us.ratio_sq / us.choice_tokens - ratio_mean * ratio_mean},
                {"val/num_eos_tokens", eos},
                {"critic/vf_explained_var", var_ret > 0 ? 1.0 - masked_var(resid, ex.mask).item<double>() / var_ret : 0.0},
                {"env/dense_reward", dense / n},
                {"env/valid_frac", valid / n},
                {"env/tool_match_frac", match / n},
                {"env/sampled_scores", sampled_n ? sampled_sum / sampled_n : dense / n},
                {"rollout/uniform_group_frac", groups_seen ? static_cast<double>(uniform_seen) / groups_seen : 0.0},
                {"rollout/rounds", rounds},
                {"rollout/groups", groups_seen},
                {"rollout/trained_responses", N},
                {"response_length/mean", step_tokens / n},
                {"grad_norm", grad_norm},
                {"lr", cfg.lr * lr_f},
                {"eps", n / step_s},
                {"rollout/tokens_per_s", step_tokens / std::max(1e-9, t_rollout)},
                {"time/rollout", t_rollout},
                {"time/score", t_score},
                {"time/update", t_update},
                {"time/step", step_s},
                {"elapsed_s", elapsed()}};
      m.update(direction);
      if (cfg.mode == "episode")
        m.update({{"env/episodes", ep_stats.episodes}, {"env/successes", ep_stats.successes}, {"env/aborted", ep_stats.aborted},
                  {"env/mean_steps", ep_stats.mean_steps}});
      metrics.write(m);
    }
    if (cfg.eval_every > 0 && st.step % cfg.eval_every == 0 && st.step < cfg.max_steps) run_eval();
    if (opt.progress)
      bar.update(st.step, "score " + text::fmt_num(mean_score, 3) + " kl " + text::fmt_num(seq_kl, 3));
    if (cfg.checkpoint_every > 0 && st.step % cfg.checkpoint_every == 0 && st.step < cfg.max_steps)
      save_checkpoint(opt.out_dir, cfg, st, policy, optim);
    if (opt.stop_after_step > 0 && st.step == opt.stop_after_step && st.step < cfg.max_steps) {
      result.stopped_early = true;
      break;
    }
  }

  // Save: the final checkpoint, the PEFT adapter, the merged model and the value head.
  if (!result.stopped_early) {
    if (st.step > first_step) run_eval();
    if (!probe.empty() && st.step > 0) {
      const auto t0 = std::chrono::steady_clock::now();
      const ProbeResult end = run_probe(sampler, probe, cfg, st.step);
      write_file_atomic(probe_path(opt.out_dir, st.step), end.file.dump(1));
      log_probe(end, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), false);
      result.probe_after = end.mean;
      if (!probe_start.means.empty()) {
        const PairedComparison c = paired_comparison(probe_start.means, end.means);
        metrics.write({{"step", st.step}, {"probe/before", c.before}, {"probe/after", c.after}, {"probe/delta", c.delta},
                       {"probe/delta_se", c.se}, {"probe/delta_lo", c.lo}, {"probe/delta_hi", c.hi},
                       {"probe/improved", c.improved}, {"probe/worsened", c.worsened}, {"probe/ties", c.ties},
                       {"probe/sign_p", c.sign_p}});
      }
    }
    save_checkpoint(opt.out_dir, cfg, st, policy, optim);
    if (opt.save_final) {
      model::save_peft_adapter(policy.net, opt.out_dir + "/adapter", cfg.policy_model);
      save_head(policy.head, opt.out_dir + "/value_head.safetensors");
      policy.net->merge_lora();
      model::SaveOptions so;
      so.tokenizer = &tok;
      model::save_pretrained(policy.net, opt.out_dir + "/model", so);
      policy.net->unmerge_lora();
      result.model_dir = opt.out_dir + "/model";
    }
  }
  if (opt.progress) bar.finish(result.scores.empty() ? "" : "score " + text::fmt_num(result.scores.back(), 3));
  result.steps = st.step;
  result.eval_score = st.eval_score;
  result.wall_s = elapsed();
  result.rollout_tokens_per_s = gen_tokens / std::max(1e-9, rollout_s);
  result.step_s = st.step > first_step ? result.wall_s / (st.step - first_step) : 0;
  return result;
}

}  // namespace russ::trainer
