// Grader self-test: the expert as the policy scores 1.0 on step-wise accuracy and validity on held-out
// guidelines, and its closed-loop success equals the simulator's own expert scans; a policy that never calls a
// tool scores 0 with every prediction NO_CALL; batched lockstep evaluation (also in groups on forks) equals
// one-at-a-time.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <memory>

#include "common/files.h"
#include "datasets/builder.h"
#include "datasets/trace.h"
#include "eval/evaluate.h"
#include "reward/protocol.h"
#include "agent/expert.h"
#include "agent/scan.h"

namespace russ {
namespace {

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

// Two evaluations of the same options scored the same steps and episodes the same way.
void expect_same_results(const EvalRun& a, const EvalRun& b) {
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (size_t i = 0; i < a.steps.size(); ++i) {
    EXPECT_EQ(a.steps[i].episode, b.steps[i].episode);
    EXPECT_EQ(a.steps[i].step, b.steps[i].step);
    EXPECT_EQ(a.steps[i].correct, b.steps[i].correct);
  }
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (size_t i = 0; i < a.episodes.size(); ++i) {
    EXPECT_EQ(a.episodes[i].seed, b.episodes[i].seed);
    EXPECT_EQ(a.episodes[i].success, b.episodes[i].success);
    EXPECT_EQ(a.episodes[i].steps, b.episodes[i].steps);
  }
}

EvalOptions small_options() {
  EvalOptions o;
  o.guidelines = {handbook().split("heldout").at(0)->id};
  o.step_seeds = 1;
  o.success_seeds = 2;
  return o;
}

TEST(Evaluate, ExpertAsThePolicyScoresOneOnStepAccuracyAndValidity) {
  rt::ExpertPolicy expert;
  const EvalRun run = evaluate_policy(handbook(), expert, small_options());
  ASSERT_GT(run.summary.step_accuracy.n, 3u);
  EXPECT_EQ(run.summary.step_accuracy.k, run.summary.step_accuracy.n);
  EXPECT_EQ(run.summary.validity.k, run.summary.validity.n);
  for (const auto& s : run.steps) EXPECT_EQ(s.predicted_tool, s.reference_tool);
  // Closed loop: exactly what the expert scans themselves give on those seeds.
  ASSERT_EQ(run.episodes.size(), 2u);
  const Guideline& g = handbook().get(small_options().guidelines[0]);
  for (const auto& e : run.episodes) {
    const rt::SuccessReport truth = rt::run_sim_scan(handbook(), g, e.seed).success;
    EXPECT_EQ(e.success, truth.success) << e.seed;
    EXPECT_EQ(e.visualized, truth.visualized) << e.seed;  // the diagnostics are the success check's own parts
    EXPECT_EQ(e.missing_steps, truth.missing_steps) << e.seed;
    EXPECT_TRUE(e.missing_steps.empty()) << e.seed;  // the expert makes every required call
  }
  EXPECT_GE(run.summary.visualized.k, run.summary.success.k);
  const nlohmann::json j = run.summary.to_json();
  for (const char* k : {"split", "step_accuracy", "success_rate", "validity", "n_steps", "n_episodes"}) EXPECT_TRUE(j.contains(k)) << k;
}

// Records the teacher-forced histories it is asked about; answers nothing.
class RecordingPolicy : public rt::Policy {
 public:
  std::string name() const override { return "recording"; }
  std::string respond(const rt::History& h) override {
    seen.push_back(h);
    return "no";
  }
  std::vector<rt::History> seen;
};

TEST(Evaluate, StepWiseHistoriesReadLikeTheSftTracesOfTheSameSeed) {
  // The model is scored on expert histories whose reasoning is written as the trace dataset writes it, so a
  // trained model meets the kind of history it was trained on (not the simulator's default expert prose).
  const std::string g = "kidney_right_flank";
  EvalOptions o;
  o.split = "train";
  o.guidelines = {g};
  o.step_seeds = 1;
  o.max_steps_per_guideline = 3;
  o.success_seeds = 0;
  RecordingPolicy p;
  evaluate_policy(handbook(), p, o);
  ASSERT_EQ(p.seen.size(), 3u);
  DatasetConfig d;
  d.guidelines = {g};
  d.first_seed = o.first_seed;
  d.seeds_per_guideline = 1;
  d.val_fraction = 0;
  d.coverage_top_up_seeds = 0;
  const std::string out = ::testing::TempDir() + "/russ_eval_traces";
  build_dataset(handbook(), d, out);
  const std::string first = read_file(out + "/train.jsonl").substr(0, read_file(out + "/train.jsonl").find('\n'));
  const TraceExample rec = parse_record(nlohmann::json::parse(first), "record 1");
  ASSERT_EQ(rec.step, 0u);
  ASSERT_GE(p.seen[1].steps.size(), 1u);
  EXPECT_EQ(p.seen[1].steps[0].response, rec.response);
}

class SilentPolicy : public rt::Policy {
 public:
  std::string name() const override { return "silent"; }
  std::string respond(const rt::History&) override { return "I would rather not."; }
};

TEST(Evaluate, APolicyThatNeverCallsScoresZero) {
  SilentPolicy p;
  EvalOptions o = small_options();
  o.success_seeds = 1;
  const EvalRun run = evaluate_policy(handbook(), p, o);
  ASSERT_GT(run.summary.step_accuracy.n, 0u);
  EXPECT_EQ(run.summary.step_accuracy.k, 0u);
  EXPECT_EQ(run.summary.validity.k, 0u);
  EXPECT_EQ(run.summary.success.k, 0u);
  for (const auto& s : run.steps) EXPECT_EQ(s.predicted_tool, "NO_CALL");
}

// The expert as a forkable policy: every fork counts the histories it answered.
class ForkableExpert : public rt::Policy, public ForkablePolicy {
 public:
  explicit ForkableExpert(std::shared_ptr<std::atomic<int>> forks) : forks_(std::move(forks)) {}
  std::string name() const override { return "forkable-expert"; }
  std::string respond(const rt::History& h) override { return expert_.respond(h); }
  std::unique_ptr<rt::Policy> fork() const override {
    ++*forks_;
    return std::make_unique<ForkableExpert>(forks_);
  }

 private:
  std::shared_ptr<std::atomic<int>> forks_;
  rt::ExpertPolicy expert_;
};

TEST(Evaluate, ParallelWorkersOnForksEqualOneAtATime) {
  EvalOptions o = small_options();
  o.success_seeds = 3;
  o.closed_loop = "parallel";
  o.workers = 2;
  auto forks = std::make_shared<std::atomic<int>>(0);
  ForkableExpert parallel(forks);
  const EvalRun a = evaluate_policy(handbook(), parallel, o);
  EXPECT_EQ(forks->load(), 4) << "two workers for the step-wise episodes, two for the closed loop";
  rt::ExpertPolicy expert;
  const EvalRun b = evaluate_policy(handbook(), expert, o);
  expect_same_results(a, b);
}

// The expert behind the batched (and forkable) interface: a policy and its forks share the count of forks and the
// largest number of histories one call answered.
class BatchedExpert : public BatchPolicy, public ForkablePolicy {
 public:
  struct Counters {
    std::atomic<int> forks{0};
    std::atomic<size_t> largest_batch{0};
  };
  explicit BatchedExpert(std::shared_ptr<Counters> c) : c_(std::move(c)) {}
  std::string name() const override { return "batched-expert"; }
  std::string respond(const rt::History& h) override { return expert_.respond(h); }
  std::vector<std::string> respond_batch(const std::vector<const rt::History*>& hs) override {
    for (size_t now = c_->largest_batch.load(); hs.size() > now && !c_->largest_batch.compare_exchange_weak(now, hs.size());) {
    }
    std::vector<std::string> out;
    for (const rt::History* h : hs) out.push_back(expert_.respond(*h));
    return out;
  }
  std::unique_ptr<rt::Policy> fork() const override {
    ++c_->forks;
    return std::make_unique<BatchedExpert>(c_);
  }

 private:
  std::shared_ptr<Counters> c_;
  rt::ExpertPolicy expert_;
};

// Lockstep evaluation with `workers` groups sharing batch_size live episodes: its results equal the plain
// expert's one at a time; returns the counters.
std::shared_ptr<BatchedExpert::Counters> expect_lockstep_equals_one_at_a_time(int batch_size, int workers) {
  EvalOptions o = small_options();
  o.step_seeds = 2;
  o.success_seeds = 4;
  o.closed_loop = "lockstep";
  o.batch_size = batch_size;
  o.workers = workers;
  auto counters = std::make_shared<BatchedExpert::Counters>();
  BatchedExpert batched(counters);
  const EvalRun a = evaluate_policy(handbook(), batched, o);
  rt::ExpertPolicy expert;
  const EvalRun b = evaluate_policy(handbook(), expert, o);
  expect_same_results(a, b);
  return counters;
}

TEST(Evaluate, BatchedLockstepEvaluationEqualsOneAtATime) {
  const auto c = expect_lockstep_equals_one_at_a_time(3, 1);
  EXPECT_EQ(c->forks.load(), 0) << "one group: the policy itself";
  EXPECT_EQ(c->largest_batch.load(), 3u) << "three live episodes answered by one call";
}

TEST(Evaluate, LockstepGroupsOnForksEqualOneAtATime) {
  const auto c = expect_lockstep_equals_one_at_a_time(4, 2);
  EXPECT_EQ(c->forks.load(), 4) << "two groups (forks) for the step-wise lanes, two for the closed loop";
  EXPECT_EQ(c->largest_batch.load(), 2u) << "each group answers its 2 live episodes at once";
}

}  // namespace
}  // namespace russ
