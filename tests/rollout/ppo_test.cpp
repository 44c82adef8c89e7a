// PPO parity and behaviour tests: GAE, whitening, reward placement, KL estimators and the KL controller against
// hand-computed reference formulas; at the first step the ratio is 1 and the KL 0; the training reward rises on an easy
// task (paired before/after probe); a run stopped after step k and resumed reproduces the uninterrupted run; the run directory layout; the
// config is strict and the shipped configs parse.
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "common/config.h"
#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "model/checkpoint.h"
#include "tests/rollout/fixture.h"
#include "trainer/ppo.h"

namespace russ::trainer {
namespace {

namespace fs = std::filesystem;
using russ::testing::ppo_fixture;

torch::Tensor t2(const std::vector<std::vector<float>>& rows) {
  std::vector<torch::Tensor> r;
  for (const auto& x : rows) r.push_back(torch::tensor(x));
  return torch::stack(r);
}

TEST(Ppo, GaeEqualsTheReferenceRecursionOnHandMadeCases) {
  // gamma = lam = 1: advantages are the reward-to-go minus the value.
  {
    const auto [a, ret] = gae(t2({{0, 0, 1}}), t2({{0.5, 0.2, 0.1}}), t2({{1, 1, 1}}), 1.0, 1.0);
    EXPECT_NEAR(a[0][0].item<float>(), 0.5, 1e-6);
    EXPECT_NEAR(a[0][1].item<float>(), 0.8, 1e-6);
    EXPECT_NEAR(a[0][2].item<float>(), 0.9, 1e-6);
    for (int t = 0; t < 3; ++t) EXPECT_NEAR(ret[0][t].item<float>(), 1.0, 1e-6);
  }
  // General gamma / lam, two rows of different lengths: compare with the recursion written out in doubles.
  const double g = 0.9, l = 0.8;
  const std::vector<std::vector<float>> r = {{0.1f, -0.2f, 0.3f, 1.0f}, {0.5f, -1.0f, 0.f, 0.f}};
  const std::vector<std::vector<float>> v = {{0.4f, 0.3f, -0.1f, 0.2f}, {0.7f, 0.6f, 9.f, 9.f}};  // 9: padding
  const std::vector<int> len = {4, 2};
  torch::Tensor mask = torch::zeros({2, 4});
  for (int i = 0; i < 2; ++i) mask[i].narrow(0, 0, len[i]).fill_(1);
  const auto [a, ret] = gae(t2(r), t2(v), mask, g, l);
  for (int i = 0; i < 2; ++i) {
    double next_a = 0;
    for (int t = len[i] - 1; t >= 0; --t) {
      const double next_v = t + 1 < len[i] ? v[i][t + 1] : 0.0;
      const double delta = r[i][t] + g * next_v - v[i][t];
      next_a = delta + g * l * next_a;
      EXPECT_NEAR(a[i][t].item<float>(), next_a, 1e-5) << i << "," << t;
      EXPECT_NEAR(ret[i][t].item<float>(), next_a + v[i][t], 1e-5);
    }
    for (int t = len[i]; t < 4; ++t) {
      EXPECT_EQ(a[i][t].item<float>(), 0.f) << "padding has no advantage";
      EXPECT_EQ(ret[i][t].item<float>(), 0.f);
    }
  }
}

TEST(Ppo, WhiteningUsesTheMaskedMeanAndUnbiasedVarianceAndZeroesPadding) {
  const torch::Tensor x = t2({{1, 2, 3}, {4, 100, -50}});
  const torch::Tensor mask = t2({{1, 1, 1}, {1, 0, 0}});
  const std::vector<double> kept = {1, 2, 3, 4};
  const double mean = 2.5;
  double ss = 0;
  for (double k : kept) ss += (k - mean) * (k - mean);
  const double var = ss / 3.0;  // Bessel
  EXPECT_NEAR(masked_mean(x, mask).item<double>(), mean, 1e-6);
  EXPECT_NEAR(masked_var(x, mask).item<double>(), var, 1e-5);
  const torch::Tensor w = masked_whiten(x, mask);
  EXPECT_NEAR(w[0][0].item<double>(), (1 - mean) / std::sqrt(var + 1e-8), 1e-5);
  EXPECT_NEAR(w[1][0].item<double>(), (4 - mean) / std::sqrt(var + 1e-8), 1e-5);
  EXPECT_EQ(w[1][1].item<float>(), 0.f);
  EXPECT_EQ(w[1][2].item<float>(), 0.f);
  const torch::Tensor w2 = masked_whiten(x, mask, /*shift_mean=*/false);
  EXPECT_NEAR(w2[0][0].item<double>(), (1 - mean) / std::sqrt(var + 1e-8) + mean, 1e-5);
}

TEST(Ppo, TheScoreSitsOnTheLastResponseTokenAndTheKlPenaltyOnEveryResponseToken) {
  const torch::Tensor mask = t2({{1, 1, 1, 0}, {1, 0, 0, 0}});
  const torch::Tensor kl = t2({{0.1f, 0.2f, 0.3f, 7.f}, {0.5f, 7.f, 7.f, 7.f}});  // 7: padding, must not count
  const torch::Tensor r = shaped_rewards(kl * mask, torch::tensor(std::vector<float>{2.f, -1.f}), mask, 0.5);
  EXPECT_NEAR(r[0][0].item<float>(), -0.05, 1e-6);
  EXPECT_NEAR(r[0][1].item<float>(), -0.10, 1e-6);
  EXPECT_NEAR(r[0][2].item<float>(), -0.15 + 2.0, 1e-6);
  EXPECT_EQ(r[0][3].item<float>(), 0.f);
  EXPECT_NEAR(r[1][0].item<float>(), -0.25 - 1.0, 1e-6);
  for (int t = 1; t < 4; ++t) EXPECT_EQ(r[1][t].item<float>(), 0.f);
}

TEST(Ppo, KlEstimatorsAndTheAdaptiveControllerFollowTheirFormulas) {
  const torch::Tensor lp = t2({{-1.0f, -2.0f}}), ref = t2({{-1.5f, -1.0f}}), mask = t2({{1, 1}});
  const torch::Tensor k1 = kl_per_token(lp, ref, mask, "k1"), k3 = kl_per_token(lp, ref, mask, "k3");
  EXPECT_NEAR(k1[0][0].item<float>(), 0.5, 1e-6);
  EXPECT_NEAR(k1[0][1].item<float>(), -1.0, 1e-6);
  EXPECT_NEAR(k3[0][0].item<float>(), std::exp(-0.5) - 1 + 0.5, 1e-6);
  EXPECT_NEAR(k3[0][1].item<float>(), std::exp(1.0) - 1 - 1.0, 1e-5);
  AdaptiveKlController c{0.1, 6.0, 100.0};
  c.update(12.0, 10);  // error clipped to +0.2
  EXPECT_NEAR(c.value, 0.1 * (1 + 0.2 * 10 / 100.0), 1e-12);
  c.update(5.4, 10);  // error -0.1
  EXPECT_NEAR(c.value, 0.1 * 1.02 * (1 - 0.1 * 0.1), 1e-12);
}

PpoConfig tiny_config() {
  PpoConfig c;
  c.policy_model = ppo_fixture().policy;
  c.train_data = ppo_fixture().train;
  c.val_data = ppo_fixture().val;
  c.handbook = ppo_fixture().handbook;
  c.lora.r = 4;
  c.lora.alpha = 8;
  c.batch_size = 8;
  c.generation_batch = 8;
  c.micro_batch = 4;
  c.max_new_tokens = 48;
  c.temperature = 1.0;
  c.max_think_chars = 6;
  c.num_ppo_epochs = 2;
  c.num_mini_batches = 2;
  c.max_steps = 4;
  c.lr = 1e-2;
  c.value_lr = 1e-2;
  c.lr_schedule = "constant";
  c.checkpoint_every = 2;
  c.eval_contexts = 2;
  c.bf16_autocast = false;
  return c;
}

std::vector<nlohmann::json> read_jsonl(const std::string& path) {
  std::vector<nlohmann::json> out;
  for (const auto& line : text::split(read_file(path), '\n'))
    if (!text::trim(line).empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

std::vector<nlohmann::json> step_lines(const std::string& path) {
  std::vector<nlohmann::json> out;
  for (const auto& j : read_jsonl(path))
    if (j.contains("objective/kl")) out.push_back(j);
  return out;
}

PpoOptions options(const std::string& dir) {
  PpoOptions o;
  o.out_dir = dir;
  o.progress = false;
  return o;
}

TEST(Ppo, AtTheFirstStepTheRatioIsOneAndTheKlZero) {
  PpoConfig c = tiny_config();
  c.max_steps = 1;
  c.num_ppo_epochs = 1;
  c.num_mini_batches = 1;
  c.micro_batch = 8;  // the minibatch is the scoring batch: the same rows, the same padding
  c.val_data.clear();
  const std::string dir = russ::testing::temp_dir("first_step");
  PpoOptions o = options(dir);
  o.save_final = false;
  train_ppo(c, o);
  const auto lines = step_lines(dir + "/metrics.jsonl");
  ASSERT_EQ(lines.size(), 1u);
  const auto& m = lines[0];
  EXPECT_EQ(m["objective/kl"].get<double>(), 0.0);
  EXPECT_EQ(m["objective/non_score_reward"].get<double>(), 0.0);
  EXPECT_NEAR(m["val/ratio"].get<double>(), 1.0, 1e-6);
  EXPECT_LT(m["val/ratio_var"].get<double>(), 1e-10);
  EXPECT_LT(m["policy/approxkl_avg"].get<double>(), 1e-12);
  EXPECT_EQ(m["policy/clipfrac_avg"].get<double>(), 0.0);
  for (const char* key : {"objective/scores", "objective/entropy", "objective/rlhf_reward", "loss/policy_avg", "loss/value_avg",
                          "val/clipfrac_avg", "policy/entropy_avg", "val/num_eos_tokens", "lr", "episode", "eps", "time/rollout",
                          "time/update", "rollout/tokens_per_s"})
    EXPECT_TRUE(m.contains(key)) << key;
  EXPECT_GT(m["objective/entropy"].get<double>(), 0.0);
}

// Still disabled: not reliable across seeds (docs/notes/issue-7.md, Session 3). With the warm start, grammar-masked
// log-probabilities and lam 1 the reward rises (seed 1: first 3 steps 0.472, last 3 0.646; seed 3: 0.391 -> 0.647),
// but seed 2 gave 0.466 -> 0.503, so a threshold of +0.25 would fail and one low enough to pass every seed would be
// close to the noise of 3 x 16 responses (~0.09). Run with --gtest_also_run_disabled_tests.
TEST(Ppo, TrainingRewardRisesOnAnEasyTaskMeasuredOnFixedProbeContexts) {
  // Every context's reference is finish{status: success} (reward 1); the warm policy answers it only a quarter of
  // the time (finish{failed}: 0.55, voice_guidance: -0.5), so the reward starts near 0.45 and must rise. The rollout
  // mean of one 16-sample batch is too noisy to judge a 20-step run by (first-3 vs last-3 steps passed +0.25 on 2 of
  // 5 seeds); the probe is not: the same contexts, sampled with the same random numbers before the first update and
  // after the last, compared pair by pair. Seeds 1-20 were tried offline (docs/notes/issue-7.md); two run here.
  for (uint64_t seed : {1ull, 2ull}) {
    PpoConfig c = tiny_config();
    c.policy_model = russ::testing::warm_policy();
    c.seed = seed;
    c.max_steps = 20;
    c.batch_size = 16;
    c.generation_batch = 16;
    c.micro_batch = 8;
    c.max_new_tokens = 80;
    c.max_think_chars = 40;
    c.lr = 2e-3;
    c.lam = 1.0;
    c.num_ppo_epochs = 2;
    c.num_mini_batches = 2;
    c.checkpoint_every = 0;
    c.kl_coef = 0.01;
    c.probe_contexts = 32;
    c.probe_samples = 8;
    c.val_data.clear();
    const std::string dir = russ::testing::temp_dir("learns-" + std::to_string(seed));
    PpoOptions o = options(dir);
    o.save_final = false;
    const PpoResult r = train_ppo(c, o);
    ASSERT_EQ(r.steps, 20);
    nlohmann::json delta;
    for (const auto& l : read_jsonl(dir + "/metrics.jsonl"))
      if (l.contains("probe/delta")) delta = l;
    ASSERT_FALSE(delta.is_null()) << "no probe/delta line in " << dir << "/metrics.jsonl";
    std::printf("seed %llu: %s\n", static_cast<unsigned long long>(seed), delta.dump().c_str());
    EXPECT_GT(delta["probe/delta_lo"].get<double>(), 0.0) << "seed " << seed << ": " << delta.dump();
    EXPECT_GT(delta["probe/delta"].get<double>(), 0.15) << "seed " << seed << ": " << delta.dump();
  }
}

TEST(Ppo, ResumeAfterStopReproducesTheUninterruptedRunAndWritesTheRunLayout) {
  const PpoConfig c = tiny_config();
  const std::string full = russ::testing::temp_dir("full"), cut = russ::testing::temp_dir("cut");
  const PpoResult a = train_ppo(c, options(full));
  ASSERT_EQ(a.steps, 4);
  PpoOptions stop = options(cut);
  stop.stop_after_step = 3;  // checkpoint at 2: step 3 is redone after the resume
  const PpoResult b1 = train_ppo(c, stop);
  EXPECT_TRUE(b1.stopped_early);
  PpoOptions resume = options(cut);
  resume.resume = true;
  const PpoResult b2 = train_ppo(c, resume);
  EXPECT_EQ(b2.steps, 4);

  const auto la = step_lines(full + "/metrics.jsonl"), lb = step_lines(cut + "/metrics.jsonl");
  ASSERT_EQ(la.size(), 4u);
  ASSERT_EQ(lb.size(), 4u);
  for (size_t i = 0; i < 4; ++i)
    for (const char* key : {"objective/scores", "objective/kl", "objective/kl_coef", "loss/policy_avg", "loss/value_avg", "grad_norm"})
      EXPECT_NEAR(la[i][key].get<double>(), lb[i][key].get<double>(), 1e-6) << "step " << i + 1 << " " << key;
  const auto ta = model::load_safetensors(full + "/adapter/adapter_model.safetensors");
  const auto tb = model::load_safetensors(cut + "/adapter/adapter_model.safetensors");
  ASSERT_EQ(ta.size(), tb.size());
  for (const auto& [name, t] : ta) EXPECT_LT((t - tb.at(name)).abs().max().item<double>(), 1e-6) << name;
  const auto va = model::load_safetensors(full + "/value_head.safetensors");
  const auto vb = model::load_safetensors(cut + "/value_head.safetensors");
  ASSERT_TRUE(va.count("v_head.summary.weight"));
  EXPECT_EQ(va.at("v_head.summary.weight").sizes(), (std::vector<int64_t>{1, 32}));
  EXPECT_LT((va.at("v_head.summary.weight") - vb.at("v_head.summary.weight")).abs().max().item<double>(), 1e-6);

  // Layout: the PEFT adapter (rank from the config), the merged model with its tokenizer, the resolved config.
  const auto ac = nlohmann::json::parse(read_file(full + "/adapter/adapter_config.json"));
  EXPECT_EQ(ac["r"].get<int>(), 4);
  EXPECT_TRUE(file_exists(full + "/model/config.json"));
  EXPECT_TRUE(file_exists(full + "/model/tokenizer.model"));
  EXPECT_TRUE(file_exists(full + "/model/model.safetensors"));
  EXPECT_EQ(nlohmann::json::parse(read_file(full + "/config.json"))["batch_size"].get<int>(), 8);
  EXPECT_TRUE(file_exists(full + "/checkpoints/step-000004/trainer_state.json"));
  EXPECT_TRUE(file_exists(full + "/checkpoints/step-000004/config.json"));
  // The merged model equals policy + adapter: its logits differ from the starting policy's.
  auto merged = model::load_pretrained(full + "/model", {"cpu", "float32"});
  auto start = model::load_pretrained(c.policy_model, {"cpu", "float32"});
  auto with_adapter = model::load_pretrained(c.policy_model, {"cpu", "float32"});
  model::load_peft_adapter(with_adapter, full + "/adapter");
  torch::NoGradGuard ng;
  const torch::Tensor ids = torch::arange(1, 20).view({1, 19});
  const torch::Tensor lm = merged->forward(ids), ls = start->forward(ids), la2 = with_adapter->forward(ids);
  EXPECT_LT((lm - la2).abs().max().item<double>(), 1e-4);
  EXPECT_GT((lm - ls).abs().max().item<double>(), 1e-4);
  // Evaluation lines on the validation contexts: the starting policy (step 0) and the final one.
  std::set<int> eval_steps;
  for (const auto& j : read_jsonl(full + "/metrics.jsonl"))
    if (j.contains("eval/scores")) eval_steps.insert(j["step"].get<int>());
  EXPECT_TRUE(eval_steps.count(0)) << "the SFT policy's score before any PPO update";
  EXPECT_TRUE(eval_steps.count(c.max_steps)) << "the final policy's score";
}

TEST(Ppo, GroupAdvantageIsTheRewardToGoMinusTheOtherResponsesMeanScore) {
  // Two contexts x 2 responses; row 1 is one token shorter (padding). Shaped rewards: a KL term on every token and
  // the score on the last one, as shaped_rewards() makes them.
  const torch::Tensor mask = t2({{1, 1, 1}, {1, 1, 0}, {1, 1, 1}, {1, 1, 1}});
  const torch::Tensor scores = torch::tensor(std::vector<float>{1.0f, -0.5f, 0.2f, 0.2f});
  const torch::Tensor kl = t2({{0.1f, 0.0f, 0.2f}, {0.0f, 0.3f, 9.f}, {0, 0, 0}, {0.1f, 0.1f, 0.1f}});
  const torch::Tensor r = shaped_rewards(kl, scores, mask, 0.5);
  const torch::Tensor a = group_advantages(r, scores, mask, 2, 1.0);
  // Row 0: reward-to-go from token 0 = 1.0 - 0.5*(0.1+0.2) = 0.85, baseline = the other row's score -0.5.
  EXPECT_NEAR(a[0][0].item<float>(), 0.85 + 0.5, 1e-6);
  EXPECT_NEAR(a[0][1].item<float>(), (1.0 - 0.1) + 0.5, 1e-6);
  EXPECT_NEAR(a[0][2].item<float>(), (1.0 - 0.1) + 0.5, 1e-6);
  EXPECT_NEAR(a[1][0].item<float>(), (-0.5 - 0.15) - 1.0, 1e-6);
  EXPECT_EQ(a[1][2].item<float>(), 0.f) << "padding has no advantage";
  // A uniform group without KL has zero advantage everywhere.
  EXPECT_NEAR(a[2][0].item<float>(), 0.0, 1e-6);
  EXPECT_NEAR(a[3][2].item<float>(), 0.2 - 0.05 - 0.2, 1e-6);
  // gamma discounts the reward-to-go.
  const torch::Tensor ag = group_advantages(r, scores, mask, 2, 0.5);
  EXPECT_NEAR(ag[0][0].item<float>(), -0.05 + 0.5 * 0.0 + 0.25 * (1.0 - 0.1) + 0.5, 1e-6);
  EXPECT_THROW(group_advantages(r, scores, mask, 3, 1.0), Error) << "4 rows are not whole groups of 3";
}

TEST(Ppo, SequenceMeanWeighsEveryResponseOnceAndTokenMeanEveryToken) {
  // Two responses of 2 and 4 chosen tokens (one forced token in the second, padding after the first).
  const torch::Tensor choice = t2({{1, 1, 0, 0, 0}, {1, 0, 1, 1, 1}});
  const torch::Tensor tok = policy_loss_weights(choice, "token_mean", 2, 6.0);
  const torch::Tensor seq = policy_loss_weights(choice, "sequence_mean", 2, 6.0);
  EXPECT_TRUE(torch::allclose(tok, t2({{1.f / 6, 1.f / 6, 0, 0, 0}, {1.f / 6, 0, 1.f / 6, 1.f / 6, 1.f / 6}})));
  EXPECT_TRUE(torch::allclose(seq, t2({{0.25f, 0.25f, 0, 0, 0}, {0.125f, 0, 0.125f, 0.125f, 0.125f}})));
  EXPECT_NEAR(seq.sum().item<double>(), 1.0, 1e-6);
  // Split over micro-batches of one row each, the weights still sum to 1 over the minibatch of 2.
  EXPECT_NEAR(policy_loss_weights(choice.narrow(0, 1, 1), "sequence_mean", 2, 6.0).sum().item<double>(), 0.5, 1e-6);
  EXPECT_THROW(policy_loss_weights(choice, "seq-mean", 2, 6.0), Error);
}

TEST(Ppo, InformativeGroupsAreThoseWhoseScoresDiffer) {
  const std::vector<bool> g = informative_groups({0.5, 0.5, 1.0, -0.5, 0.2, 0.2, 0.2, 0.2000001}, 2);
  EXPECT_EQ(g, (std::vector<bool>{false, true, false, true}));
  EXPECT_EQ(informative_groups({1, 1, 1, 1, 0, 1}, 3), (std::vector<bool>{false, true}));
  EXPECT_THROW(informative_groups({1, 2, 3}, 2), Error);
}

TEST(Ppo, PairedComparisonGivesTheMeanDifferenceItsTIntervalAndTheSignTest) {
  // Differences 0.1, 0.2, 0.3, -0.1, 0: mean 0.1, sd sqrt(0.025), t(0.975, 4) = 2.7764.
  const PairedComparison c = paired_comparison({0.5, 0.5, 0.5, 0.5, 0.5}, {0.6, 0.7, 0.8, 0.4, 0.5});
  EXPECT_EQ(c.n, 5);
  EXPECT_NEAR(c.delta, 0.1, 1e-12);
  EXPECT_NEAR(c.before, 0.5, 1e-12);
  EXPECT_NEAR(c.after, 0.6, 1e-12);
  EXPECT_NEAR(c.se, std::sqrt(0.025 / 5), 1e-12);
  EXPECT_NEAR(c.hi - c.delta, 2.7764 * std::sqrt(0.025 / 5), 0.01 * std::sqrt(0.025 / 5));
  EXPECT_NEAR(c.delta - c.lo, c.hi - c.delta, 1e-12);
  EXPECT_EQ(c.improved, 3);
  EXPECT_EQ(c.worsened, 1);
  EXPECT_EQ(c.ties, 1);
  EXPECT_NEAR(c.sign_p, 2.0 * (1 + 4) / 16, 1e-12);  // P(X <= 1 | X ~ B(4, 1/2)) doubled
  // 10 of 10 rose: p = 2 / 1024; at 64 contexts t is within 0.001 of 1.9983.
  std::vector<double> b(10, 0.0), a(10, 1.0);
  EXPECT_NEAR(paired_comparison(b, a).sign_p, 2.0 / 1024, 1e-12);
  std::vector<double> b64(64), a64(64);
  for (int i = 0; i < 64; ++i) {
    b64[i] = 0.5;
    a64[i] = 0.5 + (i % 2 ? 0.1 : -0.05);
  }
  const PairedComparison c64 = paired_comparison(b64, a64);
  EXPECT_NEAR((c64.hi - c64.delta) / c64.se, 1.9983, 0.001);
  EXPECT_THROW(paired_comparison({1, 2}, {1}), Error);
}

TEST(Ppo, TheRewardProbeComparesFixedContextsBeforeAndAfterAndReusesAMatchingStartProbe) {
  PpoConfig c = tiny_config();
  c.max_steps = 1;
  c.num_ppo_epochs = 1;
  c.val_data.clear();
  c.checkpoint_every = 0;
  c.probe_contexts = 3;
  c.probe_samples = 2;
  const std::string dir = russ::testing::temp_dir("probe");
  PpoOptions o = options(dir);
  o.save_final = false;
  const PpoResult r = train_ppo(c, o);
  ASSERT_TRUE(file_exists(dir + "/probe-step-000000.json"));
  ASSERT_TRUE(file_exists(dir + "/probe-step-000001.json"));
  const auto p0 = nlohmann::json::parse(read_file(dir + "/probe-step-000000.json"));
  ASSERT_EQ(p0["contexts"].size(), 3u);
  for (const auto& ctx : p0["contexts"]) EXPECT_EQ(ctx["scores"].size(), 2u);
  std::map<int, nlohmann::json> probe_lines;
  nlohmann::json delta;
  for (const auto& j : read_jsonl(dir + "/metrics.jsonl")) {
    if (j.contains("probe/scores")) probe_lines[j["step"].get<int>()] = j;
    if (j.contains("probe/delta")) delta = j;
  }
  ASSERT_TRUE(probe_lines.count(0) && probe_lines.count(1));
  EXPECT_NEAR(probe_lines[0]["probe/scores"].get<double>(), p0["mean"].get<double>(), 1e-12);
  EXPECT_NEAR(r.probe_before, p0["mean"].get<double>(), 1e-12);
  ASSERT_FALSE(delta.is_null());
  EXPECT_NEAR(delta["probe/delta"].get<double>(), r.probe_after - r.probe_before, 1e-9);
  EXPECT_EQ(delta["probe/improved"].get<int>() + delta["probe/worsened"].get<int>() + delta["probe/ties"].get<int>(), 3);

  // A second run of the same starting policy samples the same probe (fixed contexts and seeds) ...
  const std::string again = russ::testing::temp_dir("probe_again");
  PpoOptions o2 = options(again);
  o2.save_final = false;
  c.max_steps = 1;
  train_ppo(c, o2);
  EXPECT_EQ(nlohmann::json::parse(read_file(again + "/probe-step-000000.json")), p0);
  // ... and a run directory that already holds it reuses it instead of sampling again; other settings do not.
  const std::string reuse = russ::testing::temp_dir("probe_reuse");
  fs::create_directories(reuse);
  fs::copy_file(dir + "/probe-step-000000.json", reuse + "/probe-step-000000.json");
  PpoOptions o_reuse = options(reuse);
  o_reuse.save_final = false;
  train_ppo(c, o_reuse);
  bool reused = false;
  for (const auto& j : read_jsonl(reuse + "/metrics.jsonl"))
    if (j.contains("probe/scores") && j["step"].get<int>() == 0) reused = j.value("probe/reused", false);
  EXPECT_TRUE(reused);
  const std::string other = russ::testing::temp_dir("probe_other");
  fs::create_directories(other);
  fs::copy_file(dir + "/probe-step-000000.json", other + "/probe-step-000000.json");
  c.probe_seed += 1;
  PpoOptions o3 = options(other);
  o3.save_final = false;
  train_ppo(c, o3);
  for (const auto& j : read_jsonl(other + "/metrics.jsonl"))
    if (j.contains("probe/scores") && j["step"].get<int>() == 0) EXPECT_FALSE(j.value("probe/reused", false));
}

TEST(Ppo, GroupSamplingKeepsOnlyGroupsWhoseScoresDifferAndFillsTheBatchOverRounds) {
  PpoConfig c = tiny_config();
  c.policy_model = russ::testing::warm_policy();  // its answers differ: some groups are informative, some not
  c.max_steps = 2;
  c.num_ppo_epochs = 1;
  c.val_data.clear();
  c.checkpoint_every = 0;
  c.samples_per_context = 2;
  c.skip_uniform_groups = true;
  c.max_sampling_rounds = 3;
  c.advantage = "group";
  c.max_new_tokens = 80;
  c.max_think_chars = 40;
  const std::string dir = russ::testing::temp_dir("groups");
  PpoOptions o = options(dir);
  o.save_final = false;
  const PpoResult r = train_ppo(c, o);
  ASSERT_EQ(r.steps, 2);
  for (const auto& m : step_lines(dir + "/metrics.jsonl")) {
    const int rounds = m["rollout/rounds"].get<int>(), groups = m["rollout/groups"].get<int>();
    const int trained = m["rollout/trained_responses"].get<int>();
    const int informative = static_cast<int>(std::lround(groups * (1.0 - m["rollout/uniform_group_frac"].get<double>())));
    EXPECT_EQ(groups, rounds * c.batch_size / 2);
    EXPECT_EQ(trained % 2, 0) << "whole groups";
    if (informative == 0) {
      EXPECT_EQ(rounds, c.max_sampling_rounds);
      EXPECT_EQ(trained, c.batch_size) << "nothing informative: the last round as it is";
    } else {
      EXPECT_EQ(trained, std::min(c.batch_size, 2 * informative));
      if (trained < c.batch_size) EXPECT_EQ(rounds, c.max_sampling_rounds) << "a short batch only after the last round";
    }
    EXPECT_TRUE(std::isfinite(m["loss/policy_avg"].get<double>()));
    EXPECT_TRUE(m.contains("env/sampled_scores"));
  }
}

// The update direction check on a fixed batch: after the PPO epochs over one step's responses, the responses with a
// positive advantage are more likely under the policy than when they were sampled and those with a negative one
// less likely (update/dlogp_pos > 0 > update/dlogp_neg). Group advantage, so each response's advantage has one sign.
TEST(Ppo, AnUpdateRaisesTheLogProbabilityOfPositiveAdvantageResponsesAndLowersTheOthers) {
  PpoConfig c = tiny_config();
  c.policy_model = russ::testing::warm_policy();  // its answers differ within a group
  c.max_steps = 2;
  c.batch_size = 16;
  c.generation_batch = 16;
  c.micro_batch = 8;
  c.num_ppo_epochs = 2;
  c.num_mini_batches = 1;
  c.lr = 5e-3;
  c.val_data.clear();
  c.checkpoint_every = 0;
  c.samples_per_context = 4;
  c.advantage = "group";
  c.max_new_tokens = 80;
  c.max_think_chars = 40;
  c.log_update_direction = true;
  const std::string dir = russ::testing::temp_dir("direction");
  PpoOptions o = options(dir);
  o.save_final = false;
  train_ppo(c, o);
  const auto lines = step_lines(dir + "/metrics.jsonl");
  ASSERT_EQ(lines.size(), 2u);
  int checked = 0;
  for (const auto& m : lines) {
    ASSERT_TRUE(m.contains("update/dlogp_pos"));
    if (m["update/n_pos"].get<int>() == 0 || m["update/n_neg"].get<int>() == 0) continue;
    ++checked;
    EXPECT_GT(m["update/dlogp_pos"].get<double>(), 0.0) << m.dump();
    EXPECT_LT(m["update/dlogp_neg"].get<double>(), 0.0) << m.dump();
  }
  EXPECT_GT(checked, 0) << "no step had responses of both signs";
}

TEST(Ppo, ResumeWithoutACheckpointIsAnError) {
  PpoOptions o = options(russ::testing::temp_dir("no_ckpt"));
  o.resume = true;
  EXPECT_THROW(train_ppo(tiny_config(), o), Error);
}

TEST(PpoConfig, UnknownKeysAndContradictionsAreRejected) {
  const std::string dir = russ::testing::temp_dir("config");
  auto parse = [&](const std::string& body) {
    write_file_atomic(dir + "/c.json", body);
    return load_ppo_config(dir + "/c.json");
  };
  EXPECT_NO_THROW(parse(R"({"policy_model": "m", "train_data": "t.jsonl"})"));
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t.jsonl", "learning_rate": 1})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m"})"), Error);  // step mode needs train_data
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "kl_estimator": "k2"})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "batch_size": 1})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "lora": {"r": 8, "dropout": 0.1}})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "lora": {"rank": 8}})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "batch_size": 8, "samples_per_context": 3})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "skip_uniform_groups": true})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "advantage": "group"})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "advantage": "rloo"})"), Error);
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "probe_contexts": -1})"), Error);
  EXPECT_NO_THROW(parse(R"({"policy_model": "m", "train_data": "t", "batch_size": 8, "samples_per_context": 4,
                            "skip_uniform_groups": true, "advantage": "group", "probe_contexts": 64,
                            "log_update_direction": true, "loss_aggregation": "sequence_mean"})"));
  EXPECT_THROW(parse(R"({"policy_model": "m", "train_data": "t", "loss_aggregation": "token_sum"})"), Error);
  for (const char* bad : {R"("beta1": 7)", R"("eps": -1)", R"("weight_decay": -1)", R"("grad_clip": -5)", R"("entropy_coef": -1)",
                          R"("seed": -1)"})
    EXPECT_THROW(parse(std::string(R"({"policy_model": "m", "train_data": "t", )") + bad + "}"), Error) << bad;
  const PpoConfig d = parse(R"({"policy_model": "m", "train_data": "t.jsonl"})");
  EXPECT_EQ(d.lora.r, 8);
  EXPECT_EQ(d.num_ppo_epochs, 4);
  EXPECT_DOUBLE_EQ(d.lam, 0.95);
  EXPECT_DOUBLE_EQ(d.cliprange, 0.2);
  EXPECT_DOUBLE_EQ(d.vf_coef, 0.1);
  EXPECT_TRUE(fs::path(d.policy_model).is_absolute());
  // The resolved config reads back to the same config.
  write_file_atomic(dir + "/resolved.json", to_json(d).dump(2));
  EXPECT_EQ(to_json(load_ppo_config(dir + "/resolved.json")), to_json(d));
}

TEST(PpoConfig, TheShippedConfigsParse) {
  for (const char* name : {"ppo.json", "ppo_quick.json", "ppo_smollm2.json", "ppo_qwen3.json"}) {
    const std::string path = std::string(RUSS_SOURCE_DIR) + "/configs/" + name;
    EXPECT_NO_THROW(load_ppo_config(path)) << path;
  }
  const PpoConfig qwen = load_ppo_config(std::string(RUSS_SOURCE_DIR) + "/configs/ppo_qwen3.json");
  EXPECT_EQ(qwen.lora.r, 8);  // the paper: LoRA rank 8 for RL
  EXPECT_EQ(qwen.chat_template.chat_format, "qwen3");
}

}  // namespace
}  // namespace russ::trainer
