// russ demo — the contract end to end, without a model: validate the handbook, retrieve the guideline for
// a query, show the prompt-visible guideline, and score example responses for its first steps with the
// dense reward. Writes the resolved config and the scores to the run directory.
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/config.h"
#include "common/files.h"
#include "common/json_util.h"
#include "guidelines/handbook.h"
#include "guidelines/retrieval.h"
#include "reward/dense_reward.h"

namespace russ::app {

namespace {

struct DemoConfig {
  std::string query = "scan the right kidney";
  std::string split = "all";
  int top_k = 3;
  std::string out = "runs/demo";
};

void read_config(ConfigReader& r, DemoConfig& c) {
  r.accept("_comment");
  r.optional("query", c.query);
  r.one_of("split", c.split, {"train", "heldout", "all"});
  r.optional("top_k", c.top_k);
  r.optional("out", c.out);
  if (c.top_k < 1) r.error("top_k", "top_k must be >= 1");
}

nlohmann::json to_json(const DemoConfig& c) {
  return {{"query", c.query}, {"split", c.split}, {"top_k", c.top_k}, {"out", c.out}};
}

// Example responses for a reference call: the exact call, a wrong value, a wrong tool, broken text.
std::vector<std::pair<std::string, std::string>> variants(const ToolCall& ref, const ToolCatalog& cat) {
  std::vector<std::pair<std::string, std::string>> out;
  out.emplace_back("exact call", render_response("The guideline step says so.", ref));
  ToolCall wrong = ref;
  for (const auto& k : cat.get(ref.name).scoring) {
    if (!wrong.arguments.contains(k.key)) continue;
    auto& v = wrong.arguments[k.key];
    if (v.is_number()) v = v.get<double>() + 5.0;
    else if (v.is_string()) v = v.get<std::string>() + "_x";
    break;
  }
  out.emplace_back("one wrong value", render_response("Close, but one value is off.", wrong));
  ToolCall extra = ref;
  extra.arguments["urgency"] = "high";
  out.emplace_back("extra argument", render_response("Adds an argument nobody asked for.", extra));
  out.emplace_back("wrong tool", render_response("Picks another tool.", ToolCall{ref.name == "finish" ? "voice_guidance" : "finish", {{"status", "success"}}}));
  out.emplace_back("no tool block", "<think>I think we should scan.</think> Let us scan the kidney now.");
  return out;
}

void run_demo(const std::string& config_path, const std::string& query_override) {
  DemoConfig cfg = config_path.empty() ? DemoConfig{} : load_config<DemoConfig>(config_path);
  if (!query_override.empty()) cfg.query = query_override;

  const Handbook hb = Handbook::load(handbook_dir());
  std::printf("handbook %s: %zu guidelines (%zu train, %zu held-out), %zu tools — all valid\n", hb.dir.c_str(),
              hb.guidelines.size(), hb.split("train").size(), hb.split("heldout").size(), hb.catalog.tools().size());
  const RetrievalEval ev = evaluate_retrieval(hb.split("all"));
  std::printf("retrieval top-1 over %zu example queries: %.3f\n\n", ev.queries, ev.accuracy());

  GuidelineRetriever retriever(hb.split(cfg.split));
  const auto hits = retriever.search(cfg.query, static_cast<size_t>(cfg.top_k));
  if (hits.empty()) fail("no guideline matches the query '" + cfg.query + "'", "rephrase it or check `russ guidelines list`");
  std::printf("query: \"%s\"\n", cfg.query.c_str());
  for (const auto& h : hits) std::printf("  %6.3f  %s\n", h.score, h.guideline->id.c_str());
  const Guideline& g = *hits.front().guideline;
  std::printf("\nwhat the agent sees:\n%s\n", g.render().c_str());

  const DenseArgumentReward reward(hb.catalog);
  nlohmann::json scores = nlohmann::json::array();
  std::printf("%-5s %-18s %-16s %7s %6s %6s %7s  %s\n", "step", "tool", "response", "reward", "s_pres", "s_corr", "s_extra", "valid/error");
  for (size_t i = 0; i < g.steps.size() && i < 3; ++i) {
    const ToolCall& ref = g.steps[i].call;
    for (const auto& [label, text] : variants(ref, hb.catalog)) {
      const RewardBreakdown b = reward.score_text(ref, text);
      auto f = [](const std::optional<double>& v) { return v ? text::fmt_num(*v, 3) : std::string("-"); };
      std::printf("%-5zu %-18s %-16s %7.3f %6s %6s %7s  %s\n", i + 1, ref.name.c_str(), label.c_str(), b.reward, f(b.s_pres).c_str(),
                  f(b.s_corr).c_str(), f(b.s_extra).c_str(), b.valid ? "valid" : b.error.substr(0, 70).c_str());
      nlohmann::json j = b.to_json();
      j["step"] = i + 1;
      j["variant"] = label;
      j["response"] = text;
      scores.push_back(j);
    }
  }
  make_dirs(cfg.out);
  write_file_atomic(cfg.out + "/config.json", to_json(cfg).dump(2) + "\n");
  write_file_atomic(cfg.out + "/scores.json", nlohmann::json{{"guideline", g.id}, {"query", cfg.query}, {"scores", scores}}.dump(2) + "\n");
  std::printf("\nwrote %s/config.json and %s/scores.json\n", cfg.out.c_str(), cfg.out.c_str());
}

}  // namespace

void register_demo(CLI::App& app) {
  auto* d = app.add_subcommand("demo", "Handbook + retrieval + reward demo, no model needed");
  static std::string config, query;
  d->add_option("--config", config, "Demo config JSON (configs/demo.json)");
  d->add_option("--query", query, "Override the query");
  d->callback([] { run_demo(config, query); });
}

}  // namespace russ::app
