// Agent loop and expert: the expert follows a guideline to success and logs one JSONL line per step; the
// expert's decisions obey the README semantics (when/then/max) and end in the give-up step when the organ
// genuinely cannot be shown; invalid calls and unparseable responses become observations, never crashes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <set>

#include "guidelines/handbook.h"
#include "agent/scan.h"
#include "agent/sim_backend.h"
#include "sim/world.h"

using namespace russ;
using namespace russ::rt;

namespace {
const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}
// The branch keys (step.when.applies, step.then.jump, ...) an examination took.
std::set<std::string> branch_keys(const ScanOutcome& o) {
  std::set<std::string> keys;
  for (const BranchEvent& b : o.branches) keys.insert(b.key());
  return keys;
}
class GarbagePolicy : public Policy {
 public:
  std::string name() const override { return "garbage"; }
  std::string respond(const History&) override { return "I think I will just move the robot somewhere."; }
};
// Picks any call of any guideline at random (finish only rarely), sometimes garbage: the kind of history an
// untrained model produces.
class RandomPolicy : public Policy {
 public:
  explicit RandomPolicy(unsigned seed) : rng_(seed) {
    for (const Guideline* g : handbook().split("all"))
      for (const GuidelineStep& s : g->steps)
        if (s.call.name != "finish") calls_.push_back(s.call);
  }
  std::string name() const override { return "random"; }
  std::string respond(const History&) override {
    const unsigned r = rng_() % 100;
    if (r < 8) return "<think>hmm</think> no tool";
    if (r < 11) return render_response("done", ToolCall{"finish", {{"status", "success"}, {"summary", "random"}}});
    return render_response("random", calls_[rng_() % calls_.size()]);
  }

 private:
  std::mt19937 rng_;
  std::vector<ToolCall> calls_;
};
// Repeats the guideline's first call for ever: never reaches finish, walks the replay off the guideline.
class StuckPolicy : public Policy {
 public:
  std::string name() const override { return "stuck"; }
  std::string respond(const History& h) override { return render_response("again", h.guideline->steps.front().call); }
};
}  // namespace

TEST(Episode, ExpertScansTheRightKidneyAndLogsEveryStep) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = ::testing::TempDir() + "/russ_episode_test";
  const ScanOutcome o = run_sim_scan(handbook(), g, 1, nullptr, dir);
  EXPECT_TRUE(o.success.success) << o.success.failure;
  EXPECT_EQ(o.episode.end, EpisodeEnd::Finished);
  std::ifstream log(dir + "/episode.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(log, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j.at("step").get<int>(), lines);
    EXPECT_TRUE(j.at("valid").get<bool>());
    EXPECT_EQ(j.at("history").size(), size_t(lines));
    ++lines;
  }
  EXPECT_EQ(lines, int(o.episode.history.steps.size()));
  EXPECT_EQ(o.summary.at("tools").front(), "execute_robot");
  EXPECT_EQ(o.summary.at("tools").back(), "finish");
}

TEST(Episode, ExpertIsDeterministicPerSeed) {
  const Guideline& g = handbook().get("gallbladder_subcostal");
  const ScanOutcome a = run_sim_scan(handbook(), g, 4), b = run_sim_scan(handbook(), g, 4);
  EXPECT_EQ(a.summary.at("tools"), b.summary.at("tools"));
  EXPECT_EQ(a.summary.at("branches"), b.summary.at("branches"));
}

TEST(Expert, SearchesBesideThePlanesAndGivesUpOnAnEmptyBladder) {
  // The first seed whose bladder examination finds the bladder empty (the world's 5 % event): the runtime
  // finds nothing, the refinement searches beside the planes, and the expert takes the give-up step
  // (finish failed) instead of reporting success; ground truth agrees that nothing was visualised.
  uint64_t seed = 0;
  while (!sim::World(seed, sim::Position::Supine, sim::Organ::Bladder).bladder_empty()) ++seed;
  const ScanOutcome o = run_sim_scan(handbook(), handbook().get("bladder_suprapubic"), seed);
  EXPECT_FALSE(o.success.success);
  EXPECT_EQ(o.summary.at("finish_status"), "failed");
  const std::set<std::string> keys = branch_keys(o);
  EXPECT_TRUE(keys.count("refine.then.jump"));
  EXPECT_TRUE(keys.count("done.when.skipped"));
  EXPECT_FALSE(keys.count("done.when.applies"));
}

TEST(Expert, TurnsThePatientAndGivesUpOnAnAbsentRightKidney) {
  // The first seed whose right-kidney examination has no right kidney (the world's 1 % event: nephrectomy or
  // agenesis): the supine flank sweeps find nothing, the expert turns the patient onto the left side, the
  // sweep through the liver finds nothing either, and the expert takes the give-up step (finish failed)
  // instead of taking body-wall muscle for the kidney; ground truth agrees that nothing was visualised.
  uint64_t seed = 0;
  while (sim::World(seed, sim::Position::Supine, sim::Organ::KidneyRight).right_kidney() != sim::KidneyPlace::Absent) ++seed;
  const ScanOutcome o = run_sim_scan(handbook(), handbook().get("kidney_right_flank"), seed);
  EXPECT_FALSE(o.success.success);
  EXPECT_EQ(o.summary.at("finish_status"), "failed");
  const std::set<std::string> keys = branch_keys(o);
  EXPECT_TRUE(keys.count("reposition.when.applies"));
  EXPECT_TRUE(keys.count("reposition.then.next"));
  EXPECT_TRUE(keys.count("done.when.skipped"));
  EXPECT_FALSE(keys.count("done.when.applies"));
}

TEST(Expert, FollowsWhenAndThenWithMaxCounts) {
  // Replay a fabricated history on kidney_right_flank: the contact step's jump is taken while
  // contact_adjusted is true, at most 3 times.
  const Guideline& g = handbook().get("kidney_right_flank");
  History h;
  h.guideline = &g;
  auto push = [&](const std::string& tool, nlohmann::json observes) {
    StepRecord r;
    r.result = {{"tool", tool}, {"status", "ok"}, {"observes", observes}};
    h.steps.push_back(r);
  };
  push("execute_robot", {{"frames", 0}, {"captured_views", 3}, {"patient_moved", false}, {"breath_held", false}});
  push("plan_trajectory", {{"planned", true}, {"waypoints", 10}, {"path_length_mm", 40.0}});
  for (int i = 0; i < 4; ++i) {
    push("execute_robot", {{"frames", 10}, {"captured_views", 0}, {"patient_moved", false}, {"breath_held", false}});
    ExpertDecision d = expert_decide(g, h);
    ASSERT_EQ(g.steps[d.step].id, "contact");  // still skipped: the patient did not move
    push("adjust_contact", {{"contact", "poor"}, {"mean_confidence", 0.3}, {"contact_adjusted", true}, {"force_limit_reached", false}});
  }
  // After three jumps the fourth adjustment falls through to refine.
  const ExpertDecision d = expert_decide(g, h);
  EXPECT_EQ(g.steps[d.step].id, "refine");
  int jumps = 0, nexts = 0;
  for (const BranchEvent& b : d.branches)
    if (b.step == "contact") (b.taken ? jumps : nexts)++;
  EXPECT_EQ(jumps, 3);
  EXPECT_EQ(nexts, 1);
}

TEST(Tools, InvalidCallsBecomeObservations) {
  SimBackend sim(1, "supine", "kidney", "right");
  ToolBox tools(handbook().catalog, sim.devices(), population_atlas(), "supine");
  const ToolResult a = tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 500}}});
  EXPECT_EQ(a.status, "invalid");
  EXPECT_NE(a.observation.find("speed_mm_s"), std::string::npos);
  const ToolResult b = tools.run({"teleport", {}});
  EXPECT_EQ(b.status, "invalid");
  const ToolResult c = tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}}});
  EXPECT_EQ(c.status, "failed");  // nothing planned
  EXPECT_NE(c.observation.find("plan_trajectory"), std::string::npos);
  const ToolResult d = tools.run({"execute_robot", {{"target", "pose"}, {"pose", "home"}, {"purpose", "reposition"}, {"speed_mm_s", 40}}});
  EXPECT_EQ(d.status, "ok");
  EXPECT_EQ(d.observes.size(), 4u);  // exactly the catalog's observes for execute_robot
}

TEST(Episode, UnparseableResponsesAreObservedUntilTheStepLimit) {
  const Guideline& g = handbook().get("kidney_right_flank");
  SimBackend sim(1, "supine", "kidney", "right");
  ToolBox tools(handbook().catalog, sim.devices(), population_atlas(), "supine");
  GarbagePolicy p;
  EpisodeOptions opt;
  opt.max_steps = 5;
  const Episode ep = run_episode(p, tools, handbook().catalog, g, "scan the right kidney", opt);
  EXPECT_EQ(ep.end, EpisodeEnd::StepLimit);
  ASSERT_EQ(ep.history.steps.size(), 5u);
  EXPECT_FALSE(ep.history.steps[0].valid);
  EXPECT_NE(ep.history.steps[0].observation.find("could not be used"), std::string::npos);
}

TEST(SimCli, ScanJsonPrintsOneObjectWithTheDocumentedKeys) {
  const std::string out = ::testing::TempDir() + "/russ_sim_scan.json";
  const std::string cmd = std::string(RUSS_BINARY) + " sim scan --guideline aorta_abdominal --seed 2 --json > " + out;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out);
  const nlohmann::json j = nlohmann::json::parse(f);
  for (const char* k : {"guideline", "seed", "success", "steps", "tools", "branches", "failure"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j.at("guideline"), "aorta_abdominal");
  EXPECT_EQ(j.at("tools").size(), j.at("steps").get<size_t>());
  // An unknown guideline is a located error with exit code 1.
  EXPECT_NE(std::system((std::string(RUSS_BINARY) + " sim scan --guideline no_such_guideline 2>/dev/null").c_str()), 0);
}

TEST(Episode, AnyPolicyHistoryIsScoredWithoutThrowing) {
  // An evaluated model can produce any history; the scan must score it (branch bookkeeping best-effort,
  // "off_guideline" when the history outlives the guideline) and never throw.
  EpisodeOptions opt;
  opt.max_steps = 24;
  int off = 0, runs = 0;
  for (const char* id : {"kidney_right_flank", "gallbladder_subcostal", "lumbar_spine_prone"}) {
    const Guideline& g = handbook().get(id);
    for (unsigned seed = 0; seed < 2; ++seed) {
      RandomPolicy random(seed * 7 + 1);
      ScanOutcome o;
      ASSERT_NO_THROW(o = run_sim_scan(handbook(), g, seed, &random, "", opt)) << id << " seed " << seed;
      EXPECT_FALSE(o.summary.at("success").get<bool>() && o.summary.at("finish_status") != "success");
      EXPECT_TRUE(o.summary.at("off_guideline").is_boolean());
      ++runs;
    }
    StuckPolicy stuck;
    ScanOutcome o;
    ASSERT_NO_THROW(o = run_sim_scan(handbook(), g, 3, &stuck, "", opt)) << id;
    EXPECT_FALSE(o.success.success);
    EXPECT_EQ(o.episode.end, EpisodeEnd::StepLimit);
    off += o.off_guideline;  // 24 non-finish steps take any of these guidelines past their terminal step
    // The expert, asked for a reference call after such a history, closes the examination instead of failing.
    ExpertPolicy expert;
    std::string reply;
    ASSERT_NO_THROW(reply = expert.respond(o.episode.history));
    EXPECT_NE(reply.find("finish"), std::string::npos);
  }
  EXPECT_EQ(off, 3);
  EXPECT_EQ(runs, 6);
}
