// train_ppo(): the paper's RL stage — PPO with a fresh LoRA over tool-call rollouts, reading top to bottom in one
// function (ppo.cpp): build policy + value head → load contexts → loop (rollout, score, shape rewards, GAE,
// whiten, PPO epochs over minibatches, KL controller, log, evaluate, checkpoint) → save.
//
// Conventions (tests/trainer/ppo_test.cpp pins each):
//   - the reference policy is the same network with the adapter off, so at the first step ratio = 1 and KL = 0;
//   - per-token KL penalty in the reward (TRL/OpenAI): r_t = -kl_coef · kl_t, and the sequence score (dense
//     reward, eq. 1-4) is added on the LAST response token (verl/OpenRLHF; TRL puts it one past the end);
//   - masks cover response tokens only (the final <|im_end|> included): prompt and padding never enter a loss,
//     an advantage, a whitening statistic or a metric;
//   - GAE backwards over each response with V after the last token = 0; advantages whitened over the batch's
//     response tokens (masked mean, unbiased variance, 1e-8), padded advantages 0;
//   - losses: clipped policy loss and 0.5 · clipped value loss (clip around the old values), token means over a
//     minibatch; loss = pg + vf_coef · vf − entropy_coef · entropy; no KL term in the loss.
//
// Run directory:
//   config.json, metrics.jsonl (TRL metric names: objective/kl, objective/scores, policy/clipfrac_avg, ...)
//   checkpoints/step-NNNNNN/ trainable.pt optimizer.pt rng.pt trainer_state.json config.json adapter/ value_head.safetensors
//   adapter/ (PEFT, r 8), model/ (policy_model + adapter merged, with tokenizer), value_head.safetensors
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "trainer/ppo_config.h"

namespace russ::trainer {

struct PpoOptions {
  std::string out_dir;
  std::string handbook_dir;  // used when the config's handbook is ""
  bool resume = false;       // continue from the newest checkpoint in out_dir/checkpoints (error if none)
  bool force = false;        // as TrainOptions::force (trainer/sft.h)
  int stop_after_step = 0;   // > 0: return right after this step as a killed run would
  bool save_final = true;    // write adapter/, model/ and value_head.safetensors at the end
  bool progress = true;
};

struct PpoResult {
  int steps = 0;
  bool stopped_early = false;
  std::vector<double> scores;  // mean dense reward of each step's rollout run in this process
  double eval_score = -1;      // last eval/scores (-1: none)
  double wall_s = 0;
  double rollout_tokens_per_s = 0;  // generated tokens per second of rollout time
  double step_s = 0;                // mean wall time per PPO step in this process
  double probe_before = -1, probe_after = -1;  // probe/scores before the first update and after the last (-1: none)
  size_t contexts = 0, skipped_contexts = 0;
  std::string model_dir;
};

PpoResult train_ppo(const PpoConfig& cfg, const PpoOptions& opt);

// ---- the algorithm's pieces, exposed for the parity tests. Tensors are [N, T] over response tokens; mask is
// 1 on response tokens and 0 on padding. ----

// Mean / variance over the mask (variance unbiased: Bessel n/(n-1), as TRL's masked_var).
torch::Tensor masked_mean(const torch::Tensor& x, const torch::Tensor& mask);
torch::Tensor masked_var(const torch::Tensor& x, const torch::Tensor& mask);
// (x - mean) · rsqrt(var + 1e-8) over the mask (mean added back when !shift_mean); 0 where the mask is 0.
torch::Tensor masked_whiten(const torch::Tensor& x, const torch::Tensor& mask, bool shift_mean = true);
// Per-token KL estimate of the policy against the reference: k1 = logp − ref, k3 = (e^{ref−logp} − 1) − (ref − logp).
torch::Tensor kl_per_token(const torch::Tensor& logp, const torch::Tensor& ref, const torch::Tensor& mask,
                           const std::string& estimator);
// r_t = −kl_coef · kl_t on every response token, plus scores[i] on row i's last response token.
torch::Tensor shaped_rewards(const torch::Tensor& kl, const torch::Tensor& scores, const torch::Tensor& mask, double kl_coef);
// GAE: δ_t = r_t + γ V_{t+1} − V_t (V after the last response token = 0), A_t = δ_t + γλ A_{t+1}; returns
// (advantages, returns = A + V), both 0 on padding.
std::pair<torch::Tensor, torch::Tensor> gae(const torch::Tensor& rewards, const torch::Tensor& values,
                                            const torch::Tensor& mask, double gamma, double lam);

// The group advantage (PpoConfig::advantage "group"): rows come in groups of `group` consecutive responses to one
// context; A_t = Σ_{k>=t} γ^{k-t} r_k − (sum of the other rows' scores in the group) / (group − 1); 0 on padding.
torch::Tensor group_advantages(const torch::Tensor& rewards, const torch::Tensor& scores, const torch::Tensor& mask,
                               int group, double gamma);
// Weight of each token's policy-loss term in a minibatch of `rows` responses with `tokens` chosen tokens in all
// (PpoConfig::loss_aggregation): token_mean = choice / tokens (every chosen token of the minibatch counts the same);
// sequence_mean = choice / (the row's chosen tokens · rows) (every response counts the same, whatever its length).
// choice is [rows', T] for the rows of one micro-batch; the weights of a whole minibatch sum to 1 either way.
torch::Tensor policy_loss_weights(const torch::Tensor& choice, const std::string& aggregation, int64_t rows, double tokens);
// For rows in groups of `group` consecutive scores: true for each group whose scores are not all equal.
std::vector<bool> informative_groups(const std::vector<double>& scores, int group);

// Paired comparison of per-context means before and after (same contexts, same order): mean difference with a
// 95 % t interval, counts of contexts that rose / fell / tied, and the exact two-sided sign-test p over the
// non-tied contexts.
struct PairedComparison {
  int n = 0, improved = 0, worsened = 0, ties = 0;
  double before = 0, after = 0, delta = 0, se = 0, lo = 0, hi = 0, sign_p = 1;
};
PairedComparison paired_comparison(const std::vector<double>& before, const std::vector<double>& after);

// Ziegler et al.'s adaptive KL controller (TRL's legacy AdaptiveKLController):
// coef *= 1 + clip(kl / target − 1, −0.2, 0.2) · n_steps / horizon.
struct AdaptiveKlController {
  double value, target, horizon;
  void update(double current_kl, int n_steps);
};

}  // namespace russ::trainer
