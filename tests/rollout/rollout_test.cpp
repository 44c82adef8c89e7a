// Rollout tests on a tiny model: the batch masks cover response tokens only (prompt and padding excluded), the
// forward pass recomputes the sampler's log-probabilities, the reference (adapter off) equals the policy while the
// fresh LoRA is zero and differs once it moves, and episode mode takes the expert's call as the reference.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model/checkpoint.h"
#include "model/tool_constraint.h"
#include "rollout/rollout.h"
#include "agent/expert.h"
#include "tests/rollout/fixture.h"

namespace russ::rollout {
namespace {

using russ::testing::handbook;
using russ::testing::ppo_fixture;

struct Env {
  model::Tokenizer tok;
  model::CausalLM net{nullptr};
  ValueHead head{nullptr};
  std::unique_ptr<ChatTemplate> tmpl;
  std::unique_ptr<Sampler> sampler;
};

std::unique_ptr<Env> make_env() {
  auto e = std::make_unique<Env>();
  e->tok = model::Tokenizer::load(ppo_fixture().policy + "/tokenizer.model");
  e->net = model::load_pretrained(ppo_fixture().policy, {"cpu", "float32"});
  torch::manual_seed(3);
  model::LoraConfig lc;
  lc.r = 4;
  lc.alpha = 8;
  e->net->add_lora(lc);
  e->head = ValueHead(e->net->config().hidden_size);
  e->tmpl = std::make_unique<ChatTemplate>(ChatTemplateConfig{}, handbook().catalog.openai_tools());
  e->sampler = std::make_unique<Sampler>(e->net, e->tok, *e->tmpl, handbook().catalog);
  return e;
}

RolloutOptions sampling() {
  RolloutOptions o;
  o.temperature = 1.0;
  o.max_new_tokens = 40;
  o.max_think_chars = 8;
  o.generation_batch = 3;
  o.seed = 11;
  return o;
}

TEST(Rollout, BatchMasksCoverResponseTokensOnlyAndGatherTheStateBeforeEachToken) {
  std::vector<Sample> s(2);
  s[0].prompt = {5, 6, 7};
  s[0].response = {8};
  s[1].prompt = {5};
  s[1].response = {10, 11, 12, 13};
  const TokenBatch b = make_batch(s, {0, 1});
  ASSERT_EQ(b.ids.sizes(), (std::vector<int64_t>{2, 5}));
  ASSERT_EQ(b.mask.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_EQ(b.tokens, 9);
  ASSERT_TRUE(b.attn.defined());
  // Row 0: prompt, response, one padding cell; its mask has 1 response token, then padding.
  const std::vector<int64_t> ids0 = {5, 6, 7, 8, 0}, attn0 = {1, 1, 1, 1, 0};
  for (int t = 0; t < 5; ++t) {
    EXPECT_EQ(b.ids[0][t].item<int64_t>(), ids0[t]);
    EXPECT_EQ(b.attn[0][t].item<int64_t>(), attn0[t]);
    EXPECT_EQ(b.attn[1][t].item<int64_t>(), 1);
  }
  const std::vector<float> mask0 = {1, 0, 0, 0}, mask1 = {1, 1, 1, 1};
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(b.mask[0][j].item<float>(), mask0[j]);
    EXPECT_EQ(b.mask[1][j].item<float>(), mask1[j]);
  }
  // Response token j is predicted by position P + j - 1 (never a prompt-internal target); targets are the response ids.
  EXPECT_EQ(b.gather[0][0].item<int64_t>(), 2);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(b.gather[1][j].item<int64_t>(), j);
  EXPECT_EQ(b.targets[0][0].item<int64_t>(), 8);
  EXPECT_EQ(b.targets[0][1].item<int64_t>(), 0);
  EXPECT_EQ(b.targets[1][3].item<int64_t>(), 13);
}

TEST(Rollout, ForwardRecomputesSamplerLogprobsAndTheReferenceEqualsThePolicyWhileTheAdapterIsZero) {
  auto e = make_env();
  const auto ctx = load_step_contexts(ppo_fixture().train, {}, e->tok, 0);
  ASSERT_EQ(ctx.size(), 10u);
  const std::vector<StepContext> some(ctx.begin(), ctx.begin() + 5);
  std::vector<Sample> s = e->sampler->sample_steps(some, sampling());
  ASSERT_EQ(s.size(), 5u);
  // Without the allowed sets the forward pass recomputes the sampler's whole-vocabulary log-probabilities.
  std::vector<Sample> plain = s;
  for (auto& x : plain) x.allowed.clear();
  score_samples(e->net, e->head, plain, 1.0, /*bf16=*/false, 2);
  for (const auto& x : plain)
    for (size_t j = 0; j < x.response.size(); ++j)
      EXPECT_NEAR(x.logprobs[j], x.sampler_logprobs[j], 2e-4) << x.context_id << " token " << j;
  // With them (the default), log-probabilities are of the grammar-masked distribution the sampler drew from: a
  // forced token has log-probability exactly 0, every other one at least its whole-vocabulary value.
  score_samples(e->net, e->head, s, 1.0, /*bf16=*/false, 2);
  int forced = 0, chosen = 0;
  for (const auto& x : s) {
    ASSERT_FALSE(x.response.empty());
    ASSERT_EQ(x.logprobs.size(), x.response.size());
    ASSERT_EQ(x.values.size(), x.response.size());
    ASSERT_EQ(x.allowed_count.size(), x.response.size());
    EXPECT_EQ(x.reference.name, "finish");
    for (size_t j = 0; j < x.response.size(); ++j) {
      ASSERT_GE(x.allowed_count[j], 1);
      if (x.allowed_count[j] == 1) {
        ++forced;
        EXPECT_EQ(x.logprobs[j], 0.f) << x.context_id << " token " << j;
      } else {
        ++chosen;
        EXPECT_GE(x.logprobs[j], x.sampler_logprobs[j] - 2e-4) << x.context_id << " token " << j;
        EXPECT_LE(x.logprobs[j], 0.f);
      }
      EXPECT_EQ(x.logprobs[j], x.ref_logprobs[j]) << "B = 0: adapter on and off must agree bit for bit";
    }
  }
  EXPECT_GT(forced, 0);
  EXPECT_GT(chosen, 0);
  // The dense reward of each response is the reward of its text against the reference.
  const DenseArgumentReward reward(handbook().catalog);
  for (const auto& x : s) EXPECT_DOUBLE_EQ(x.score, reward.score_text(x.reference, x.text).reward);

  // Move the adapter: the policy changes, the reference (adapter off) does not.
  {
    torch::NoGradGuard ng;
    for (auto& p : e->net->lora_parameters()) p.add_(torch::randn_like(p) * 0.5);
  }
  std::vector<Sample> moved = s;
  score_samples(e->net, e->head, moved, 1.0, false, 2);
  double diff = 0, ref_diff = 0;
  for (size_t i = 0; i < s.size(); ++i)
    for (size_t j = 0; j < s[i].response.size(); ++j) {
      diff += std::abs(moved[i].logprobs[j] - s[i].logprobs[j]);
      ref_diff += std::abs(moved[i].ref_logprobs[j] - s[i].ref_logprobs[j]);
    }
  EXPECT_GT(diff, 1e-2);
  EXPECT_LT(ref_diff, 1e-4);
  EXPECT_TRUE(e->net->adapters_enabled());
}

TEST(Rollout, SamplingIsGroundedInEachContextsGuidelineAsEvaluationDecodes) {
  // A random policy on a real guideline's prompt: with the evaluation's grammar (the default keys, one step's values)
  // every sampled call is one the grounded grammar accepts; the catalog's grammar alone lets values the guideline
  // never states through.
  auto e = make_env();
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string guideline = g.render();
  StepContext c;
  c.prompt_ids = e->tok.encode(e->tmpl->render_prompt({g.queries.front(), guideline, {}}));
  c.reference = g.steps.front().call;
  c.guideline = guideline;
  std::vector<StepContext> many;
  for (int i = 0; i < 24; ++i) {
    StepContext x = c;
    x.id = "kidney#" + std::to_string(i);
    many.push_back(x);
  }
  RolloutOptions o = sampling();
  o.max_new_tokens = 120;
  o.max_think_chars = 4;
  o.generation_batch = 8;
  const auto grounded_tools = model::restrict_enums_to_context(handbook().catalog.openai_tools(), guideline,
                                                               model::default_context_keys(), true);
  model::ToolGrammarOptions go;
  go.max_think_chars = o.max_think_chars;
  go.sorted_keys = true;
  const model::ToolCallGrammar grounded(grounded_tools, go);
  auto accepted = [&](const Sample& x) {
    model::ToolCallGrammar::State st = grounded.initial();
    return grounded.feed(st, x.text) && grounded.complete(st);
  };
  o.context_enum_keys = model::default_context_keys();
  int complete = 0;
  for (const Sample& x : e->sampler->sample_steps(many, o)) {
    if (x.finish_reason != "eos") continue;  // cut at max_new_tokens: not a whole call
    ++complete;
    EXPECT_TRUE(accepted(x)) << x.text;
  }
  EXPECT_GT(complete, 4);
  o.context_enum_keys.clear();
  int outside = 0;
  for (const Sample& x : e->sampler->sample_steps(many, o)) outside += x.finish_reason == "eos" && !accepted(x);
  EXPECT_GT(outside, 0) << "the ungrounded grammar should let some value the guideline does not state through";
}

TEST(Rollout, TheValueLossTrainsOnlyTheHeadUnlessItsGradientIsLetIntoThePolicy) {
  auto e = make_env();
  const auto ctx = load_step_contexts(ppo_fixture().train, {}, e->tok, 0);
  const std::vector<StepContext> some(ctx.begin(), ctx.begin() + 3);
  const std::vector<Sample> s = e->sampler->sample_steps(some, sampling());
  const TokenBatch b = make_batch(s, {0, 1, 2}, e->net->config().vocab_size);
  auto lora_grad = [&](bool into_policy) {
    for (auto& p : e->net->parameters()) p.mutable_grad() = torch::Tensor();
    for (auto& p : e->head->parameters()) p.mutable_grad() = torch::Tensor();
    const ForwardOut f = forward_batch(e->net, &e->head, b, 1.0, false, false, into_policy);
    (f.values - 1.0).pow(2).sum().backward();
    double lora = 0;
    for (const auto& p : e->net->lora_parameters())
      if (p.grad().defined()) lora += p.grad().abs().sum().item<double>();
    EXPECT_GT(e->head->summary->weight.grad().abs().sum().item<double>(), 0.0) << "the head always learns";
    return lora;
  };
  EXPECT_EQ(lora_grad(false), 0.0) << "detached: the value loss leaves the adapter alone";
  EXPECT_GT(lora_grad(true), 0.0) << "shared: the value loss reaches the adapter";
}

TEST(Rollout, EpisodeModeTakesTheExpertsCallAtEveryStateThePolicyReaches) {
  auto e = make_env();
  const Guideline* g = handbook().split("train").front();
  RolloutOptions o = sampling();
  o.generation_batch = 1;
  Sampler::EpisodeStats st;
  const std::vector<Sample> s = e->sampler->sample_episodes(handbook(), {{g, 3}}, o, /*max_episode_steps=*/3, &st);
  EXPECT_EQ(st.episodes, 1);
  ASSERT_GE(s.size(), 1u);
  ASSERT_LE(s.size(), 3u);
  rt::History empty;
  empty.guideline = g;
  EXPECT_EQ(s[0].reference, rt::expert_decide(*g, empty).call);
  for (const auto& x : s) {
    EXPECT_FALSE(x.response.empty());
    EXPECT_FALSE(x.reference.name.empty());
  }
  // Later states carry the policy's own history in the prompt: the prompts grow.
  for (size_t i = 1; i < s.size(); ++i) EXPECT_GT(s[i].prompt.size(), s[i - 1].prompt.size());
}

}  // namespace
}  // namespace russ::rollout
