// Tests of the value augmentation of training guidelines: redrawn numbers change in the step text and the
// annotation together, stay in the catalog's and the supervisor's limits, are deterministic per seed, and a
// build with augmentation writes traces whose call values are the ones the guideline text states.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "common/files.h"
#include "datasets/augment.h"
#include "datasets/builder.h"
#include "datasets/trace.h"
#include "tests/support/handbook.h"

using namespace russ;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {
const Handbook& handbook() { return russ::testing::default_handbook(); }

// A build of one guideline's first seeds, every episode on a redrawn copy, into a fresh temp directory.
DatasetConfig redraw_all(const std::string& guideline, int seeds, std::string& out) {
  DatasetConfig c;
  c.guidelines = {guideline};
  c.seeds_per_guideline = seeds;
  c.val_fraction = 0.0;
  c.coverage_top_up_seeds = 0;
  c.augment.fraction = 1.0;
  out = (fs::temp_directory_path() / ("russ_augment_" + guideline)).string();
  fs::remove_all(out);
  return c;
}
}  // namespace

TEST(Augment, RedrawsNumbersInTextAndCallTogetherWithinLimits) {
  const Guideline& g = handbook().get("aorta_abdominal");
  std::vector<ValueChange> changes;
  const Guideline a = augment_values(g, handbook().catalog, 7, 0.3, &changes);
  ASSERT_GE(changes.size(), 5u);  // capture speed, sweep speed and force, contact (3), refine (2)
  for (const ValueChange& c : changes) {
    const int k = a.step_index(c.step);
    ASSERT_GE(k, 0);
    const GuidelineStep& st = a.steps[static_cast<size_t>(k)];
    const GuidelineStep& orig = g.steps[static_cast<size_t>(k)];
    EXPECT_NE(c.from, c.to) << c.key;
    EXPECT_DOUBLE_EQ(orig.call.arguments[c.key].get<double>(), c.from);
    EXPECT_DOUBLE_EQ(st.call.arguments[c.key].get<double>(), c.to);
    EXPECT_NE(st.text, orig.text);
    EXPECT_LE(std::fabs(c.to - c.from), 0.3 * c.from + 0.5) << c.key;  // + rounding to the original's decimals
    if (c.key.find("force") != std::string::npos) EXPECT_LE(c.to, 24.0);
    if (c.key == "min_confidence") EXPECT_LE(c.to, 0.9);
  }
  // the rendered guideline states the new sweep values
  const GuidelineStep& sweep = a.steps[static_cast<size_t>(a.step_index("sweep"))];
  std::ostringstream speed;
  speed << sweep.call.arguments["speed_mm_s"].get<double>() << " mm/s";
  EXPECT_NE(a.render().find(speed.str()), std::string::npos) << a.render();
  // annotations other than values are untouched
  ASSERT_EQ(a.steps.size(), g.steps.size());
  for (size_t i = 0; i < g.steps.size(); ++i) {
    EXPECT_EQ(a.steps[i].call.name, g.steps[i].call.name);
    EXPECT_EQ(a.steps[i].id, g.steps[i].id);
    for (auto it = g.steps[i].call.arguments.begin(); it != g.steps[i].call.arguments.end(); ++it)
      if (!it.value().is_number() && it.key() != "message") EXPECT_EQ(a.steps[i].call.arguments[it.key()], it.value());
  }
}

TEST(Augment, IsDeterministicPerSeedAndVariesAcrossSeeds) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const Guideline a = augment_values(g, handbook().catalog, 11, 0.3);
  const Guideline b = augment_values(g, handbook().catalog, 11, 0.3);
  const Guideline c = augment_values(g, handbook().catalog, 12, 0.3);
  EXPECT_EQ(a.render(), b.render());
  EXPECT_NE(a.render(), c.render());
  EXPECT_NE(a.render(), g.render());
}

TEST(Augment, EpisodeShareFollowsTheFraction) {
  AugmentConfig none, all, some;
  all.fraction = 1.0;
  some.fraction = 0.5;
  int picked = 0;
  for (uint64_t s = 0; s < 400; ++s) {
    EXPECT_FALSE(augment_episode(none, "aorta_abdominal", s));
    EXPECT_TRUE(augment_episode(all, "aorta_abdominal", s));
    picked += augment_episode(some, "aorta_abdominal", s);
  }
  EXPECT_GT(picked, 160);
  EXPECT_LT(picked, 240);
}

TEST(Augment, BuildWritesRedrawnEpisodesWhoseCallsStateTheTextsValues) {
  std::string out;
  const DatasetConfig c = redraw_all("aorta_abdominal", 3, out);
  const DatasetReport rep = build_dataset(handbook(), c, out);
  EXPECT_EQ(rep.manifest["augment"]["redrawn_guideline_copies"].get<size_t>(), 3u);
  std::istringstream in(read_file(out + "/train.jsonl"));
  std::string line;
  int n = 0, checked = 0;
  std::set<std::string> sweep_speeds;
  while (std::getline(in, line)) {
    const TraceExample ex = parse_record(json::parse(line), "line " + std::to_string(++n));
    ASSERT_TRUE(ex.metadata.contains("values_redrawn"));
    if (ex.metadata["guideline_step"] == "sweep") {
      std::ostringstream speed;
      speed << ex.call.arguments["speed_mm_s"].get<double>() << " mm/s";
      EXPECT_NE(ex.prompt.guideline.find(speed.str()), std::string::npos) << speed.str();
      sweep_speeds.insert(speed.str());
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
  EXPECT_GT(sweep_speeds.size(), 1u);  // three seeds, three draws
}

TEST(Augment, HeldOutGuidelinesAreNeverRedrawnInEvaluationSets) {
  std::string out;
  DatasetConfig c = redraw_all("fast_ruq", 1, out);
  c.split = "heldout";
  c.allow_heldout = true;
  // a held-out trace set quotes held-out text, so the leakage check refuses it; the manifest is written first
  EXPECT_THROW(build_dataset(handbook(), c, out), Error);
  const json manifest = json::parse(read_file(out + "/manifest.json"));
  EXPECT_EQ(manifest["augment"]["redrawn_guideline_copies"].get<size_t>(), 0u);
}

TEST(Augment, NameRelabellingRenamesOrgansAndLandmarksInEveryTextAndCall) {
  std::string out;
  DatasetConfig c = redraw_all("kidney_right_flank", 2, out);
  c.augment.names = true;
  build_dataset(handbook(), c, out);
  std::istringstream in(read_file(out + "/train.jsonl"));
  std::string line;
  int n = 0, plans = 0;
  while (std::getline(in, line)) {
    const json rec = json::parse(line);
    const TraceExample ex = parse_record(rec, "line " + std::to_string(++n));
    ASSERT_TRUE(ex.metadata.contains("names_relabelled"));
    std::map<std::string, std::string> renamed;
    for (const auto& ch : ex.metadata["names_relabelled"]) renamed[ch["from"]] = ch["to"];
    ASSERT_TRUE(renamed.count("kidney"));
    EXPECT_NE(renamed["kidney"], "kidney");
    EXPECT_EQ(rec["messages"].dump().find("\"kidney\""), std::string::npos);  // no call keeps the old enum value
    EXPECT_EQ(ex.prompt.guideline.find(" kidney "), std::string::npos);
    if (ex.call.name == "plan_trajectory") {
      ++plans;
      EXPECT_EQ(ex.call.arguments["organ"], renamed["kidney"]);
      for (const char* k : {"start", "end", "organ"})  // the guideline text names what the call copies
        EXPECT_NE(ex.prompt.guideline.find(ex.call.arguments[k].get<std::string>()), std::string::npos) << k;
    }
  }
  EXPECT_GT(plans, 0);
}

namespace {
bool states_value(const std::string& text, const json& v) {
  if (v.is_string()) return text::names_identifier(text, v.get<std::string>());
  if (v.is_number()) return text::states_number(text::lower(text), v.get<double>());
  return true;
}
}  // namespace

TEST(Augment, RestructuringDropsAndBorrowsStepsThatStillStateTheirValues) {
  const auto donors = handbook().split("train");
  int dropped = 0, borrowed = 0, unchanged = 0;
  for (const Guideline* g : donors) {
    for (uint64_t seed = 0; seed < 12; ++seed) {
      std::vector<std::string> changes;
      const Guideline r = augment_structure(*g, donors, handbook().catalog, seed, &changes);
      if (changes.empty()) ++unchanged;
      for (const auto& c : changes) (c.rfind("dropped ", 0) == 0 ? dropped : borrowed) += 1;
      // the examination's spine and its ends are kept, in order
      for (const char* id : {"capture", "plan", "sweep", "done", "give_up"}) EXPECT_GE(r.step_index(id), 0) << g->id << " " << id;
      EXPECT_LT(r.step_index("capture"), r.step_index("plan"));
      EXPECT_LT(r.step_index("plan"), r.step_index("sweep"));
      EXPECT_TRUE(r.steps.back().terminal) << g->id;
      EXPECT_FALSE(r.step_index("relax") >= 0 && r.step_index("breath") >= 0) << g->id << " seed " << seed;
      std::set<std::string> ids;
      for (const auto& st : r.steps) {
        EXPECT_TRUE(ids.insert(st.id).second) << g->id << ": step '" << st.id << "' twice";
        if (st.then) {
          EXPECT_GE(r.step_index(st.then->step), 0) << g->id << ": " << st.id << " jumps nowhere";
        }
        if (st.call.arguments.contains("organ")) {
          EXPECT_EQ(st.call.arguments["organ"], g->organ) << g->id << " " << st.id;
        }
        const ToolSpec* spec = handbook().catalog.find(st.call.name);
        ASSERT_NE(spec, nullptr);
        for (const auto& k : spec->scoring) {
          if (!k.mentioned || !st.call.arguments.contains(k.key)) continue;
          EXPECT_TRUE(states_value(st.text, st.call.arguments[k.key])) << g->id << " seed " << seed << " step " << st.id
                                                                        << " does not state " << k.key << ": " << st.text;
        }
        EXPECT_TRUE(handbook().catalog.validate(st.call).empty()) << g->id << " " << st.id;
      }
      // deterministic per seed
      std::vector<std::string> again;
      const Guideline r2 = augment_structure(*g, donors, handbook().catalog, seed, &again);
      EXPECT_EQ(changes, again);
      EXPECT_EQ(r.render(), r2.render());
    }
  }
  EXPECT_GT(dropped, 30);
  EXPECT_GT(borrowed, 30);
  EXPECT_LT(unchanged, 6);  // a copy nearly always differs from its guideline
}

TEST(Augment, ABorrowedStepNamesTheGuidelinesOwnOrgan) {
  // The aorta guideline has no breath hold: some seed borrows one (with its release) from a donor, and the
  // borrowed texts name the aorta, not the donor's organ.
  const Guideline& g = handbook().get("aorta_abdominal");
  const auto donors = handbook().split("train");
  bool found = false;
  for (uint64_t seed = 0; seed < 60 && !found; ++seed) {
    const Guideline r = augment_structure(g, donors, handbook().catalog, seed);
    const int b = r.step_index("breath");
    if (b < 0) continue;
    found = true;
    EXPECT_LT(b, r.step_index("sweep"));
    EXPECT_GT(r.step_index("release"), r.step_index("sweep"));
    for (const char* other : {"gallbladder", "liver", "pancreas", "spleen", "IVC"})
      EXPECT_FALSE(text::contains_whole_word(r.steps[static_cast<size_t>(b)].text, other)) << r.steps[static_cast<size_t>(b)].text;
  }
  EXPECT_TRUE(found);
}

TEST(Augment, BuildRunsTheExpertOnRestructuredGuidelines) {
  std::string out;
  DatasetConfig c = redraw_all("kidney_left_flank", 4, out);
  c.augment.structure = 1.0;
  const DatasetReport rep = build_dataset(handbook(), c, out);
  EXPECT_EQ(rep.manifest["augment"]["restructured_guideline_copies"].get<size_t>(), 4u);
  std::istringstream in(read_file(out + "/train.jsonl"));
  std::string line;
  int n = 0;
  std::set<std::string> renders;
  while (std::getline(in, line)) {
    const TraceExample ex = parse_record(json::parse(line), "line " + std::to_string(++n));
    ASSERT_TRUE(ex.metadata.contains("structure_changed")) << "line " << n;
    EXPECT_FALSE(ex.metadata["structure_changed"].empty());
    renders.insert(ex.prompt.guideline);
    // a refinement the expert calls is the guideline's own (kept, or borrowed and renamed to the kidney)
    const std::string& gtext = ex.prompt.guideline;
    if (ex.call.name == "refine_trajectory") {
      EXPECT_NE(gtext.find("Segment the kidney"), std::string::npos) << gtext;
    }
  }
  EXPECT_GT(n, 0);
  EXPECT_GT(renders.size(), 1u);  // four seeds, different workflows
  EXPECT_EQ(renders.count(handbook().get("kidney_left_flank").render()), 0u);
}
