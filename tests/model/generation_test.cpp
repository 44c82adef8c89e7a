// Generation: cached decoding equals recomputation, batching does not change results (also over the row cache), log-probs are those of the
// policy, sampling options behave, stop strings cut, and constrained decoding of a random model yields only
// schema-valid tool calls.
#include <gtest/gtest.h>

#include "common/error.h"
#include "model/generate.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using russ::model::testing::handbook_tools;
using russ::model::testing::protocol_tokenizer;
using russ::model::testing::tiny_config;

namespace {

CausalLM random_model(int64_t vocab = 128, uint64_t seed = 1, double std = 0.3) {
  CausalLM m(tiny_config("qwen3", vocab));
  m->init_weights(seed, std);
  m->eval();
  return m;
}

// Greedy decoding by recomputing the whole sequence each step (no cache).
std::vector<int> greedy_recompute(CausalLM& m, std::vector<int> ids, int n) {
  torch::NoGradGuard g;
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    torch::Tensor t = torch::tensor(std::vector<int64_t>(ids.begin(), ids.end())).unsqueeze(0);
    const int next = m->forward(t)[0][-1].argmax().item<int>();
    out.push_back(next);
    ids.push_back(next);
  }
  return out;
}

}  // namespace

TEST(Generation, CachedGreedyDecodingEqualsRecomputation) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 20;
  opt.eos_ids = {-1};
  const std::vector<int> prompt = {5, 17, 3, 99, 42};
  const auto out = gen.generate({prompt}, opt);
  EXPECT_EQ(out[0].tokens, greedy_recompute(m, prompt, 20));
  EXPECT_EQ(out[0].finish_reason, "length");
}

TEST(Generation, BatchedPromptsOfDifferentLengthsMatchOneAtATime) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 12;
  opt.eos_ids = {-1};
  const std::vector<std::vector<int>> prompts = {{1, 2, 3, 4, 5, 6, 7}, {9}, {10, 11, 12}};
  const auto batched = gen.generate(prompts, opt);
  for (size_t i = 0; i < prompts.size(); ++i) {
    const auto single = gen.generate({prompts[i]}, opt);
    EXPECT_EQ(batched[i].tokens, single[0].tokens) << "row " << i;
    for (size_t t = 0; t < single[0].logprobs.size(); ++t)
      EXPECT_NEAR(batched[i].logprobs[t], single[0].logprobs[t], 1e-4) << "row " << i << " step " << t;
  }
}

TEST(Generation, PrefixCachedGenerationOfAGrowingConversationEqualsFreshGeneration) {
  CausalLM m = random_model();
  Generator cached(m, nullptr), fresh(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 6;
  opt.eos_ids = {-1};
  // An agent's prompts: each one is the previous prompt + its response + an observation; the third diverges
  // inside the earlier response (a prompt that is not an extension), the fourth starts over.
  std::vector<int> prompt = {5, 17, 3, 99, 42};
  std::vector<std::vector<int>> prompts;
  for (int turn = 0; turn < 3; ++turn) {
    prompts.push_back(prompt);
    const auto r = fresh.generate({prompt}, opt)[0];
    prompt.insert(prompt.end(), r.tokens.begin(), r.tokens.end());
    prompt.insert(prompt.end(), {7, 8, 9});
  }
  prompts.push_back({prompts[2].begin(), prompts[2].end() - 2});
  prompts.back().push_back(11);
  prompts.push_back({60, 61});
  // Reused = the common prefix with prompt + response minus its last token (never fed back).
  const std::vector<int64_t> expect_reuse = {0, 10, 19, 21, 0};
  for (size_t i = 0; i < prompts.size(); ++i) {
    const auto a = cached.generate_cached(prompts[i], opt);
    const auto b = fresh.generate({prompts[i]}, opt)[0];
    EXPECT_EQ(a.tokens, b.tokens) << "prompt " << i;
    for (size_t t = 0; t < b.logprobs.size(); ++t) EXPECT_NEAR(a.logprobs[t], b.logprobs[t], 1e-4) << i << "/" << t;
    EXPECT_EQ(cached.reused_tokens(), expect_reuse[i]) << "prompt " << i;
  }
  EXPECT_GT(cached.cached_tokens().size(), 2u);
}

TEST(Generation, RowCachedConversationsInOneBatchEqualFreshGeneration) {
  // Three conversations answered together for several rounds, as the lockstep evaluation asks them: each
  // round every conversation grows by its response and an observation, one conversation ends after round 1 and a
  // new one (sharing only a first token) takes its place, and the calls list the conversations in a different
  // order each time. Every response equals a fresh one-prompt generation, and after round 0 each conversation
  // prefills only its new tokens.
  CausalLM m = random_model();
  Generator rows(m, nullptr), fresh(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 7;
  opt.eos_ids = {3};  // a random model hits it now and then: rows finish at different steps
  std::vector<std::vector<int>> conv = {{5, 17, 4, 99, 42}, {9, 8}, {20, 21, 22, 23, 24, 25, 26, 27}};
  for (int round = 0; round < 4; ++round) {
    if (round == 2) conv[1] = {5, 60, 61};
    std::vector<size_t> order = {0, 1, 2};
    std::rotate(order.begin(), order.begin() + round % 3, order.end());
    std::vector<std::vector<int>> prompts;
    for (size_t c : order) prompts.push_back(conv[c]);
    const int64_t prefilled_before = rows.stats().prefilled_tokens;
    const auto got = rows.generate_rows(prompts, opt);
    ASSERT_EQ(got.size(), 3u);
    int64_t expect_prefilled = 0;
    for (size_t k = 0; k < order.size(); ++k) {
      const auto ref = fresh.generate({prompts[k]}, opt)[0];
      EXPECT_EQ(got[k].tokens, ref.tokens) << "round " << round << " conversation " << order[k];
      EXPECT_EQ(got[k].finish_reason, ref.finish_reason) << "round " << round << " conversation " << order[k];
      for (size_t t = 0; t < ref.logprobs.size(); ++t) EXPECT_NEAR(got[k].logprobs[t], ref.logprobs[t], 1e-4);
      auto& c = conv[order[k]];
      expect_prefilled += round == 0 || (round == 2 && order[k] == 1) ? static_cast<int64_t>(c.size()) : 4;
      c.insert(c.end(), ref.tokens.begin(), ref.tokens.end());
      c.insert(c.end(), {7, 8, 9});
    }
    // A grown conversation prefills its last response token (never fed back) and the 3 observation tokens.
    EXPECT_EQ(rows.stats().prefilled_tokens - prefilled_before, expect_prefilled) << "round " << round;
  }
  EXPECT_EQ(rows.stats().calls, 4);
}

TEST(Generation, LogProbsAreThoseOfTheTemperatureScaledPolicy) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 10;
  opt.temperature = 0.7;
  opt.seed = 11;
  opt.eos_ids = {-1};
  const std::vector<int> prompt = {3, 1, 4, 1, 5};
  const auto out = gen.generate({prompt}, opt)[0];
  std::vector<int64_t> all(prompt.begin(), prompt.end());
  all.insert(all.end(), out.tokens.begin(), out.tokens.end());
  torch::NoGradGuard g;
  const torch::Tensor lp = torch::log_softmax(m->forward(torch::tensor(all).unsqueeze(0))[0] / 0.7, -1);
  for (size_t t = 0; t < out.tokens.size(); ++t)
    EXPECT_NEAR(out.logprobs[t], lp[prompt.size() - 1 + t][out.tokens[t]].item<float>(), 1e-4) << t;
}

TEST(Generation, SamplingIsSeededAndTopKOneOrTinyTopPIsGreedy) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 15;
  opt.eos_ids = {-1};
  const auto greedy = gen.generate({{7, 8, 9}}, opt)[0].tokens;
  opt.temperature = 1.0;
  opt.seed = 1;
  const auto s1 = gen.generate({{7, 8, 9}}, opt)[0].tokens;
  EXPECT_EQ(s1, gen.generate({{7, 8, 9}}, opt)[0].tokens);
  opt.seed = 2;
  EXPECT_NE(s1, gen.generate({{7, 8, 9}}, opt)[0].tokens);
  opt.top_k = 1;
  EXPECT_EQ(gen.generate({{7, 8, 9}}, opt)[0].tokens, greedy);
  opt.top_k = 0;
  opt.top_p = 1e-6;
  EXPECT_EQ(gen.generate({{7, 8, 9}}, opt)[0].tokens, greedy);
}

TEST(Generation, StopsAtEndOfSequenceIds) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = 20;
  opt.eos_ids = {-1};
  const auto free_run = gen.generate({{1, 2}}, opt)[0].tokens;
  opt.eos_ids = {free_run[3]};
  const auto out = gen.generate({{1, 2}}, opt)[0];
  EXPECT_EQ(out.finish_reason, "eos");
  EXPECT_EQ(out.tokens.back(), free_run[3]);
  EXPECT_LE(out.tokens.size(), 4u);
}

TEST(Generation, ConstrainedDecodingOfARandomModelYieldsOnlySchemaValidCalls) {
  const Tokenizer& tok = protocol_tokenizer();
  const auto tools = handbook_tools();
  CausalLM m = random_model(tok.vocab_size(), 3, 0.5);
  Generator gen(m, &tok, tools);
  GenerationOptions opt;
  opt.max_new_tokens = 600;
  opt.temperature = 1.0;
  opt.constrained = true;
  opt.grammar.max_think_chars = 40;
  const std::vector<int> prompt = tok.encode("<|im_start|>assistant\n");
  std::set<std::string> names;
  for (uint64_t seed : {1, 2, 3}) {
    opt.seed = seed;
    const auto outs = gen.generate(std::vector<std::vector<int>>(6, prompt), opt);
    for (const auto& o : outs) {
      ASSERT_EQ(o.finish_reason, "eos") << o.text;
      const auto open = o.text.find("</think><tool>"), close = o.text.rfind("</tool>");
      ASSERT_EQ(o.text.rfind("<think>", 0), 0u) << o.text;
      ASSERT_NE(open, std::string::npos) << o.text;
      ASSERT_EQ(close + 7, o.text.size()) << o.text;
      const std::string json = o.text.substr(open + 14, close - open - 14);
      nlohmann::json call;
      ASSERT_NO_THROW(call = nlohmann::json::parse(json)) << json;
      EXPECT_EQ(russ::model::testing::schema_violation(tools, call), "") << json;
      names.insert(call["name"].get<std::string>());
      // SentencePiece's own decoding of the tokens (minus the end-of-turn id) has the same tool block.
      const std::string decoded = tok.decode(std::vector<int>(o.tokens.begin(), o.tokens.end() - 1));
      EXPECT_EQ(decoded.substr(decoded.find("</think>")), o.text.substr(open));
    }
  }
  EXPECT_GE(names.size(), 2u) << "a random policy should reach several tools";
}

TEST(Generation, StopStringsCutTheText) {
  const Tokenizer& tok = protocol_tokenizer();
  CausalLM m = random_model(tok.vocab_size(), 3, 0.5);
  Generator gen(m, &tok, handbook_tools());
  GenerationOptions opt;
  opt.max_new_tokens = 200;
  opt.temperature = 1.0;
  opt.constrained = true;
  opt.grammar.max_think_chars = 10;
  opt.stop = {"</think>"};
  const auto o = gen.generate({tok.encode("<|im_start|>assistant\n")}, opt)[0];
  EXPECT_EQ(o.finish_reason, "stop");
  EXPECT_EQ(o.text.rfind("<think>", 0), 0u);
  EXPECT_EQ(o.text.find("</think>"), std::string::npos);
}

TEST(Generation, ConstrainedModeNeedsTheCatalog) {
  CausalLM m = random_model();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.constrained = true;
  EXPECT_THROW(gen.generate({{1}}, opt), russ::Error);
}

// Per-row grammars: each row of one batch obeys its own grammar (here: finish with one status each).
TEST(Generation, EachRowFollowsItsOwnGrammar) {
  const Tokenizer& tok = protocol_tokenizer();
  const auto tools = handbook_tools();
  CausalLM m = random_model(tok.vocab_size(), 3, 0.5);
  Generator gen(m, &tok, tools);
  auto only = [&](const std::string& tool, const std::string& status) {
    nlohmann::json t = nlohmann::json::array();
    for (const auto& e : tools)
      if (e["function"]["name"] == tool) t.push_back(e);
    t[0]["function"]["parameters"]["properties"]["status"]["enum"] = {status};
    return t;
  };
  GenerationOptions opt;
  opt.max_new_tokens = 300;
  opt.temperature = 1.0;
  opt.constrained = true;
  opt.grammar.max_think_chars = 10;
  const ToolCallGrammar success(only("finish", "success"), opt.grammar), failed(only("finish", "failed"), opt.grammar);
  opt.row_grammars = {&success, &failed, &success};
  const std::vector<int> prompt = tok.encode("<|im_start|>assistant\n");
  for (uint64_t seed : {1, 2}) {
    opt.seed = seed;
    const auto outs = gen.generate_rows(std::vector<std::vector<int>>(3, prompt), opt);
    ASSERT_EQ(outs.size(), 3u);
    for (int b = 0; b < 3; ++b) {
      EXPECT_EQ(outs[b].finish_reason, "eos") << outs[b].text;
      EXPECT_NE(outs[b].text.find(b == 1 ? "\"status\": \"failed\"" : "\"status\": \"success\""), std::string::npos) << outs[b].text;
    }
  }
  opt.row_grammars = {&success};  // one grammar for two prompts
  EXPECT_THROW(gen.generate(std::vector<std::vector<int>>(2, prompt), opt), russ::Error);
}
