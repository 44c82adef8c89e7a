// Copy probe: a policy that answers with the reference calls scores 1 everywhere; one that copies every name
// but no number is caught on the numbers only; one that never calls scores 0; the tasks are deterministic in the
// seed and fresh across seeds.
#include <gtest/gtest.h>

#include <map>

#include "eval/copy_probe.h"
#include "reward/protocol.h"

namespace russ {
namespace {

CopyProbeOptions small_probe() {
  CopyProbeOptions o;
  o.episodes = 12;
  o.seed = 99;
  return o;
}

// Looks up a prompt's reference response by (guideline text, number of earlier turns): the oracle of the tests.
struct Oracle {
  std::map<std::pair<std::string, size_t>, const TraceTurn*> by_prompt;
  explicit Oracle(const std::vector<ProbeTask>& tasks) {
    for (const ProbeTask& t : tasks)
      for (size_t i = 0; i < t.episode.turns.size(); ++i) by_prompt[{t.episode.guideline_text, i}] = &t.episode.turns[i];
  }
  const TraceTurn& turn(const PromptInput& p) const { return *by_prompt.at({p.guideline, p.history.size()}); }
};

TEST(CopyProbe, ReferenceCallsScoreOneOnEveryMeasure) {
  const CopyProbeOptions opt = small_probe();
  const std::vector<ProbeTask> tasks = copy_probe_tasks(opt);
  const Oracle oracle(tasks);
  const CopyProbeResult r = run_copy_probe(opt, [&](const SyntheticTask&, const std::vector<PromptInput>& prompts) {
    std::vector<std::string> out;
    for (const auto& p : prompts) out.push_back(oracle.turn(p).response);
    return out;
  });
  ASSERT_GT(r.exact.n, 12u);
  EXPECT_EQ(r.exact.k, r.exact.n);
  EXPECT_EQ(r.tool.k, r.tool.n);
  EXPECT_EQ(r.validity.k, r.validity.n);
  EXPECT_GT(r.name_args.n, 0u);
  EXPECT_GT(r.number_args.n, 0u);
  EXPECT_EQ(r.name_args.k, r.name_args.n);
  EXPECT_EQ(r.number_args.k, r.number_args.n);
  EXPECT_GT(r.exact_non_terminal.n, 0u);
  EXPECT_EQ(r.exact_non_terminal.k, r.exact_non_terminal.n);
}

TEST(CopyProbe, WrongNumbersAreCaughtAndNamesStillCount) {
  const CopyProbeOptions opt = small_probe();
  const std::vector<ProbeTask> tasks = copy_probe_tasks(opt);
  const Oracle oracle(tasks);
  size_t steps_with_numbers = 0;
  const CopyProbeResult r = run_copy_probe(opt, [&](const SyntheticTask&, const std::vector<PromptInput>& prompts) {
    std::vector<std::string> out;
    for (const auto& p : prompts) {
      ToolCall c = oracle.turn(p).call;
      bool changed = false;
      for (auto& [k, v] : c.arguments.items())
        if (v.is_number()) v = v.get<double>() + 37.0, changed = true;
      steps_with_numbers += changed;
      out.push_back(render_response("copying", c));
    }
    return out;
  });
  ASSERT_GT(steps_with_numbers, 0u);
  EXPECT_EQ(r.tool.k, r.tool.n);
  EXPECT_EQ(r.number_args.k, 0u);
  EXPECT_EQ(r.name_args.k, r.name_args.n);
  EXPECT_EQ(r.exact.k, r.exact.n - steps_with_numbers);
}

TEST(CopyProbe, APolicyThatNeverCallsScoresZero) {
  const CopyProbeResult r = run_copy_probe(small_probe(), [](const SyntheticTask&, const std::vector<PromptInput>& prompts) {
    return std::vector<std::string>(prompts.size(), "I am not sure.");
  });
  EXPECT_EQ(r.exact.k, 0u);
  EXPECT_EQ(r.tool.k, 0u);
  EXPECT_EQ(r.validity.k, 0u);
  EXPECT_EQ(r.name_args.n, 0u);
}

TEST(CopyProbe, TasksAreFixedBySeedAndFreshAcrossSeeds) {
  CopyProbeOptions a = small_probe(), b = small_probe();
  const auto t1 = copy_probe_tasks(a), t2 = copy_probe_tasks(a);
  ASSERT_EQ(t1.size(), t2.size());
  for (size_t i = 0; i < t1.size(); ++i) EXPECT_EQ(t1[i].episode.guideline_text, t2[i].episode.guideline_text);
  b.seed = 100;
  const auto t3 = copy_probe_tasks(b);
  size_t same = 0;
  for (size_t i = 0; i < t1.size(); ++i) same += t1[i].episode.guideline_text == t3[i].episode.guideline_text;
  EXPECT_EQ(same, 0u);
}

TEST(CopyProbe, WrongResponseCountIsAnError) {
  EXPECT_THROW(run_copy_probe(small_probe(), [](const SyntheticTask&, const std::vector<PromptInput>&) {
    return std::vector<std::string>{};
  }), Error);
}

}  // namespace
}  // namespace russ
