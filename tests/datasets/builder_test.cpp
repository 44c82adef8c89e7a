// Tests of the trace dataset builder over the simulator: records parse back and match the expert, the
// build is deterministic, held-out guidelines never enter, and a leaking handbook fails the build.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/files.h"
#include "datasets/builder.h"
#include "datasets/trace.h"
#include "tests/support/handbook.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {
const Handbook& handbook() { return russ::testing::default_handbook(); }
DatasetConfig small() {
  DatasetConfig c;
  c.guidelines = {"kidney_right_flank", "bladder_suprapubic"};
  c.seeds_per_guideline = 3;
  c.val_fraction = 0.34;
  c.coverage_top_up_seeds = 0;
  return c;
}
std::string dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / ("russ_builder_" + name);
  fs::remove_all(d);
  return d.string();
}
}  // namespace

TEST(DatasetBuilder, WritesParseableRecordsWithManifestAndStats) {
  const std::string out = dir("a");
  const DatasetReport rep = build_dataset(handbook(), small(), out);
  EXPECT_EQ(rep.episodes, 6u);
  EXPECT_GT(rep.train_records, 0u);
  EXPECT_GT(rep.val_records, 0u);
  EXPECT_TRUE(rep.manifest["leakage"]["ok"].get<bool>());
  EXPECT_EQ(rep.manifest["template"], "russ-compact-v1");
  for (const char* f : {"train.jsonl", "val.jsonl", "config.json", "manifest.json", "stats.json"}) EXPECT_TRUE(file_exists(out + "/" + f)) << f;
  const json stats = dataset_stats(out);
  EXPECT_EQ(stats["train"]["examples"].get<size_t>(), rep.train_records);
  EXPECT_EQ(stats["train"]["episodes"].get<size_t>(), 4u);  // 2 guidelines x 2 training seeds
  // every record's target is a valid call for the catalog, and its metadata names a training guideline
  std::istringstream in(read_file(out + "/train.jsonl"));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    const TraceExample ex = parse_record(json::parse(line), "line " + std::to_string(++n));
    EXPECT_TRUE(parse_response(ex.response, &handbook().catalog).valid()) << ex.response;
    EXPECT_EQ(handbook().get(ex.metadata["guideline"]).split, "train");
  }
}

TEST(DatasetBuilder, IsDeterministicForAConfig) {
  const std::string a = dir("det_a"), b = dir("det_b");
  DatasetConfig c = small();
  c.guidelines = {"bladder_suprapubic"};
  build_dataset(handbook(), c, a);
  build_dataset(handbook(), c, b);
  EXPECT_EQ(read_file(a + "/train.jsonl"), read_file(b + "/train.jsonl"));
  EXPECT_EQ(read_file(a + "/manifest.json"), read_file(b + "/manifest.json"));
}

TEST(DatasetBuilder, TheNumberOfScanningThreadsDoesNotChangeTheDataset) {
  const std::string a = dir("workers_1"), b = dir("workers_3");
  DatasetConfig c = small();
  c.coverage_top_up_seeds = 4;
  c.workers = 1;
  build_dataset(handbook(), c, a);
  c.workers = 3;
  build_dataset(handbook(), c, b);
  for (const char* f : {"train.jsonl", "val.jsonl", "stats.json"}) EXPECT_EQ(read_file(a + "/" + f), read_file(b + "/" + f)) << f;
}

TEST(DatasetBuilder, CoverageTopUpAddsOnlyEpisodesWithNewBranches) {
  DatasetConfig c = small();
  c.guidelines = {"kidney_right_flank"};
  c.seeds_per_guideline = 2;
  c.val_fraction = 0;
  c.coverage_top_up_seeds = 10;
  const DatasetReport rep = build_dataset(handbook(), c, dir("topup"));
  const json g = rep.manifest["per_guideline"]["kidney_right_flank"];
  EXPECT_EQ(rep.episodes, 2u) << "top-up episodes are not counted as base episodes";
  EXPECT_EQ(g["kept"].get<int>(), 2 + g["top_up_episodes"].get<int>());
  EXPECT_GT(g["top_up_episodes"].get<int>(), 0) << "two seeds cannot cover every branch";
  DatasetConfig base = c;
  base.coverage_top_up_seeds = 0;
  const json g0 = build_dataset(handbook(), base, dir("topup0")).manifest["per_guideline"]["kidney_right_flank"];
  EXPECT_GT(g["branches_covered"].get<int>(), g0["branches_covered"].get<int>());
}

TEST(DatasetBuilder, RefusesHeldOutGuidelines) {
  DatasetConfig c = small();
  c.split = "all";
  c.guidelines = {"appendix_rlq"};
  EXPECT_THROW(build_dataset(handbook(), c, dir("held")), Error);
}

TEST(DatasetBuilder, ALeakingTrainingGuidelineFailsTheBuild) {
  Handbook hb = handbook();
  Guideline* g = nullptr;
  for (auto& x : hb.guidelines)
    if (x.id == "bladder_suprapubic") g = &x;
  ASSERT_NE(g, nullptr);
  const Guideline& held = hb.get("appendix_rlq");
  g->steps.back().text = "Otherwise finish. " + held.steps[2].text;  // quote a held-out step into the prompt
  DatasetConfig c = small();
  c.guidelines = {"bladder_suprapubic"};
  c.seeds_per_guideline = 1;
  c.val_fraction = 0;
  const std::string out = dir("leak");
  try {
    build_dataset(hb, c, out);
    FAIL() << "the leak was not detected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("leakage check failed"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("appendix_rlq"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(file_exists(out + "/train.jsonl"));
  EXPECT_FALSE(json::parse(read_file(out + "/manifest.json"))["leakage"]["ok"].get<bool>());
}

#include <httplib.h>

#include <thread>

TEST(DatasetBuilder, TeacherResponsesAreJudgedAndCountedOverHttp) {
  // A teacher that always proposes finishing successfully: right only at the success-finish steps.
  httplib::Server svr;
  std::atomic<int> calls{0};
  svr.Post("/v1/chat/completions", [&](const httplib::Request& req, httplib::Response& res) {
    ++calls;
    const json body = json::parse(req.body);
    EXPECT_TRUE(body.contains("tools"));
    const std::string text = render_response("The kidney is visualised, so the examination is complete.",
                                             ToolCall{"finish", {{"status", "success"}, {"summary", "Right kidney visualised in a longitudinal flank sweep."}}});
    res.set_content(json{{"choices", json::array({{{"message", {{"role", "assistant"}, {"content", text}}}}})}}.dump(), "application/json");
  });
  const int port = svr.bind_to_any_port("127.0.0.1");
  std::thread th([&] { svr.listen_after_bind(); });
  while (!svr.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));

  DatasetConfig c = small();
  c.guidelines = {"kidney_right_flank"};
  c.seeds_per_guideline = 2;
  c.val_fraction = 0;
  c.teacher.enabled = true;
  c.teacher.client.base_url = "http://127.0.0.1:" + std::to_string(port) + "/v1";
  c.teacher.client.backoff_s = 0.01;
  const std::string out = dir("teacher");
  const DatasetReport rep = build_dataset(handbook(), c, out);
  svr.stop();
  th.join();

  const json t = rep.manifest["teacher"];
  EXPECT_EQ(t["requested"].get<int>(), calls.load());
  EXPECT_EQ(t["requested"].get<size_t>(), rep.train_records);
  EXPECT_EQ(t["request_failures"], 0);
  EXPECT_GE(t["accepted"].get<int>() + t["repaired"].get<int>(), 1) << t.dump();
  EXPECT_GE(t["rejected"].get<int>(), 5) << t.dump();
  const json stats = dataset_stats(out);
  EXPECT_EQ(stats["train"]["sources"]["teacher"].get<int>(), t["accepted"].get<int>() + t["repaired"].get<int>());
}

TEST(DatasetBuilder, MixesFreshSyntheticRehearsalEpisodesIntoTrainOnly) {
  DatasetConfig c = small();
  c.synthetic_episodes = 5;
  const std::string out = dir("synthetic");
  const DatasetReport rep = build_dataset(handbook(), c, out);
  EXPECT_TRUE(rep.manifest["leakage"]["ok"].get<bool>());
  const json stats = dataset_stats(out);
  EXPECT_EQ(stats["train"]["episodes"].get<size_t>(), 4u + 5u);
  EXPECT_EQ(stats["val"]["episodes"].get<size_t>(), 2u);
  std::istringstream in(read_file(out + "/train.jsonl"));
  std::string line;
  std::set<std::string> synthetic, tool_sets;
  int n = 0;
  while (std::getline(in, line)) {
    const TraceExample ex = parse_record(json::parse(line), "line " + std::to_string(++n));
    if (ex.metadata["source"] != "synthetic") continue;
    synthetic.insert(ex.episode_id);
    tool_sets.insert(json::parse(line)["tools"].dump());
  }
  EXPECT_EQ(synthetic.size(), 5u);
  EXPECT_GT(tool_sets.size(), 1u);  // each a freshly drawn task with its own tools
}
