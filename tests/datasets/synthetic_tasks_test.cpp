// Tests of the synthetic tool-use task generator: every task passes the handbook validator's checks
// against its own catalog, episodes follow the workflow and end, and the records round-trip.
#include <gtest/gtest.h>

#include <set>

#include "common/source_map.h"
#include "datasets/synthetic_tasks.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {
// The task's guideline as a handbook document, so the real validator can judge it.
json as_document(const SyntheticTask& t) {
  json steps = json::array();
  for (const auto& s : t.guideline.steps) {
    json j = {{"id", s.id}, {"text", s.text}, {"call", {{"tool", s.call.name}, {"arguments", s.call.arguments}}}};
    if (s.when) j["when"] = s.when->source();
    if (s.then) j["then"] = {{"goto", s.then->step}, {"max", s.then->max}, {"when", s.then->when->source()}};
    steps.push_back(j);
  }
  return {{"id", "synthetic"}, {"split", "train"}, {"title", t.guideline.title}, {"organ", t.guideline.organ}, {"side", "midline"},
          {"patient_position", "supine"}, {"queries", {t.query, "q2", "q3"}}, {"steps", steps}};
}
}  // namespace

TEST(SyntheticTasks, EveryTaskPassesTheValidatorAgainstItsOwnCatalog) {
  SyntheticTaskGenerator gen({});
  std::mt19937_64 rng(123);
  for (int i = 0; i < 300; ++i) {
    const SyntheticTask t = gen.generate(rng);
    const Document doc = parse_json_document(as_document(t).dump(), "synthetic.json");
    std::vector<Diagnostic> diags;
    parse_guideline(doc, t.catalog, diags);
    std::string all;
    for (const auto& d : diags) all += d.str() + "\n";
    ASSERT_TRUE(diags.empty()) << "task " << i << ":\n" << all << t.guideline.render();
  }
}

TEST(SyntheticTasks, EpisodesEndWithATerminalCallAndValidResponses) {
  SyntheticTaskGenerator gen({});
  std::mt19937_64 rng(7);
  std::set<std::string> branches;
  size_t turns = 0;
  for (int i = 0; i < 200; ++i) {
    const SyntheticTask t = gen.generate(rng);
    const TraceEpisode ep = gen.run_episode(t, 1000 + i, "syn/" + std::to_string(i));
    ASSERT_FALSE(ep.turns.empty());
    EXPECT_TRUE(t.catalog.get(ep.turns.back().call.name).terminal) << ep.guideline_text;
    for (const auto& turn : ep.turns) {
      const auto p = parse_response(turn.response, &t.catalog);
      EXPECT_TRUE(p.valid()) << p.error << "\n" << turn.response;
      branches.insert(turn.branch);
      ++turns;
    }
  }
  EXPECT_TRUE(branches.count("repeat")) << "no loop was ever taken";
  EXPECT_TRUE(branches.count("skip")) << "no step was ever skipped";
  EXPECT_GT(turns, 1000u);
}

TEST(SyntheticTasks, GenerationIsDeterministicForASeedAndVariesAcrossSeeds) {
  SyntheticTaskGenerator gen({});
  std::mt19937_64 a(5), b(5), c(6);
  const SyntheticTask ta = gen.generate(a), tb = gen.generate(b), tc = gen.generate(c);
  EXPECT_EQ(ta.guideline.render(), tb.guideline.render());
  EXPECT_NE(ta.guideline.render(), tc.guideline.render());
  EXPECT_EQ(gen.run_episode(ta, 1, "x").turns.size(), gen.run_episode(tb, 1, "x").turns.size());
}

TEST(SyntheticTasks, RecordsRoundTripThroughTheJsonlForm) {
  SyntheticTaskGenerator gen({});
  std::mt19937_64 rng(9);
  const SyntheticTask t = gen.generate(rng);
  const TraceEpisode ep = gen.run_episode(t, 3, "syn/3");
  ChatTemplate tmpl({"compact", 0}, t.tools_openai);
  const auto recs = episode_records(ep, tmpl);
  ASSERT_EQ(recs.size(), ep.turns.size());
  for (size_t k = 0; k < recs.size(); ++k) {
    const TraceExample ex = parse_record(json::parse(recs[k].dump()), "line " + std::to_string(k + 1));
    EXPECT_EQ(ex.response, ep.turns[k].response);
    EXPECT_EQ(ex.call, ep.turns[k].call);
    EXPECT_EQ(tmpl.render_prompt(ex.prompt), tmpl.render_prompt(ep.prompt_before(k)));
    EXPECT_EQ(ex.metadata["step"], k);
  }
  EXPECT_THROW(parse_record(json{{"messages", json::array()}}, "line 9"), Error);
}
