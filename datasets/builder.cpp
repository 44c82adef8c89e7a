// Implementation of the SFT trace dataset builder and its statistics.
#include "datasets/builder.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "common/text.h"
#include "datasets/leakage.h"
#include "datasets/rationale.h"
#include "datasets/synthetic_tasks.h"
#include "datasets/teacher.h"
#include "datasets/trace.h"
#include "guidelines/workflow.h"
#include "agent/expert.h"
#include "agent/scan.h"

namespace russ {

using nlohmann::json;

void read_config(ConfigReader& r, TeacherConfig& c) {
  r.optional("enabled", c.enabled);
  read_config(r, c.client);  // the client keys sit beside "enabled"
}

static void read_config(ConfigReader& r, AugmentConfig& c) {
  r.optional("fraction", c.fraction);
  r.optional("spread", c.spread);
  r.optional("names", c.names);
  r.optional("structure", c.structure);
  if (c.fraction < 0 || c.fraction > 1) r.error("fraction", "fraction must be in [0, 1]");
  if (c.structure < 0 || c.structure > 1) r.error("structure", "structure must be in [0, 1]");
  if (c.spread <= 0 || c.spread >= 1) r.error("spread", "spread must be in (0, 1)");
}

void read_config(ConfigReader& r, DatasetConfig& c) {
  r.accept("_comment");
  r.one_of("split", c.split, {"train", "heldout", "all"});
  r.optional("guidelines", c.guidelines);
  r.optional("seeds_per_guideline", c.seeds_per_guideline);
  int64_t first = static_cast<int64_t>(c.first_seed);
  r.optional("first_seed", first);
  c.first_seed = static_cast<uint64_t>(first);
  r.optional("val_fraction", c.val_fraction);
  r.optional("coverage_top_up_seeds", c.coverage_top_up_seeds);
  r.optional("only_successful", c.only_successful);
  r.optional("allow_heldout", c.allow_heldout);
  r.optional("workers", c.workers);
  if (c.workers < 1 || c.workers > 64) r.error("workers", "workers must be in [1, 64]");
  r.section("augment", c.augment);
  r.optional("synthetic_episodes", c.synthetic_episodes);
  int64_t sseed = static_cast<int64_t>(c.synthetic_seed);
  r.optional("synthetic_seed", sseed);
  c.synthetic_seed = static_cast<uint64_t>(sseed);
  if (c.synthetic_episodes < 0) r.error("synthetic_episodes", "synthetic_episodes must be >= 0");
  if (sseed < 0) r.error("synthetic_seed", "synthetic_seed must be >= 0");
  r.section("chat_template", c.chat_template);
  r.section("teacher", c.teacher);
  // upper bounds: the builder sizes its per-guideline tables by these before running anything
  if (c.seeds_per_guideline < 1 || c.seeds_per_guideline > 100000)
    r.error("seeds_per_guideline", "seeds_per_guideline must be in [1, 100000]");
  if (c.coverage_top_up_seeds > 100000) r.error("coverage_top_up_seeds", "coverage_top_up_seeds must be at most 100000");
  if (c.synthetic_episodes > 1000000) r.error("synthetic_episodes", "synthetic_episodes must be at most 1000000");
  if (first < 0) r.error("first_seed", "first_seed must be >= 0");
  if (c.coverage_top_up_seeds < 0) r.error("coverage_top_up_seeds", "coverage_top_up_seeds must be >= 0");
  if (c.val_fraction < 0 || c.val_fraction >= 1) r.error("val_fraction", "val_fraction must be in [0, 1)");
  if (c.split != "train" && !c.allow_heldout)
    r.error("split", "split '" + c.split + "' includes held-out guidelines", "held-out guidelines never enter training data; set allow_heldout only for evaluation trace sets");
}

json to_json(const DatasetConfig& c) {
  json teacher = to_json(c.teacher.client);
  teacher["enabled"] = c.teacher.enabled;
  return {{"split", c.split},
          {"guidelines", c.guidelines},
          {"seeds_per_guideline", c.seeds_per_guideline},
          {"first_seed", c.first_seed},
          {"val_fraction", c.val_fraction},
          {"coverage_top_up_seeds", c.coverage_top_up_seeds},
          {"workers", c.workers},
          {"only_successful", c.only_successful},
          {"allow_heldout", c.allow_heldout},
          {"augment", {{"fraction", c.augment.fraction}, {"spread", c.augment.spread}, {"names", c.augment.names}, {"structure", c.augment.structure}}},
          {"synthetic_episodes", c.synthetic_episodes},
          {"synthetic_seed", c.synthetic_seed},
          {"chat_template", to_json(c.chat_template)},
          {"teacher", teacher}};
}

namespace {

std::string branch_label(const Guideline& g, const StepDecision& d) {
  if (d.via_jump) return g.steps[static_cast<size_t>(d.jump_from)].id + ".then.jump";
  std::vector<std::string> parts;
  if (d.jump_exhausted && d.jump_from >= 0) parts.push_back(g.steps[static_cast<size_t>(d.jump_from)].id + ".then.exhausted");
  for (int k : d.skipped) parts.push_back(g.steps[static_cast<size_t>(k)].id + ".when.skipped");
  if (g.steps[static_cast<size_t>(d.step)].when) parts.push_back(g.steps[static_cast<size_t>(d.step)].id + ".when.applies");
  return parts.empty() ? "linear" : text::join(parts, "+");
}

// Every branch key a guideline can produce.
std::set<std::string> possible_branches(const Guideline& g) {
  std::set<std::string> out;
  for (const auto& s : g.steps) {
    if (s.when) {
      out.insert(s.id + ".when.applies");
      out.insert(s.id + ".when.skipped");
    }
    if (s.then) out.insert(s.id + ".then.jump");
  }
  return out;
}

std::string jsonl(const std::vector<json>& records) {
  std::string s;
  for (const auto& r : records) s += r.dump() + "\n";
  return s;
}

}  // namespace

namespace {

// The expert's examinations of (guideline, seed) jobs on `workers` threads (the expert and the simulator are per
// episode, so the outcomes do not depend on the thread count); `done` runs under a lock after each one.
std::vector<rt::ScanOutcome> scan_parallel(const Handbook& hb, const std::vector<std::pair<const Guideline*, uint64_t>>& jobs,
                                           int workers, const std::function<void(const Guideline&)>& done) {
  std::vector<rt::ScanOutcome> out(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex m;
  std::vector<std::exception_ptr> errors(static_cast<size_t>(workers));
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      try {
        for (size_t j = next++; j < jobs.size(); j = next++) {
          const Guideline& g = *jobs[j].first;
          const uint64_t seed = jobs[j].second;
          rt::ExpertPolicy expert(std::make_shared<WorkflowRationale>(seed, &hb.catalog));
          out[j] = rt::run_sim_scan(hb, g, seed, &expert, "", {}, g.queries[seed % g.queries.size()]);
          std::lock_guard<std::mutex> lk(m);
          done(g);
        }
      } catch (...) {
        errors[static_cast<size_t>(w)] = std::current_exception();
        next = jobs.size();
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace

DatasetReport build_dataset(const Handbook& hb, const DatasetConfig& cfg, const std::string& out_dir) {
  std::vector<const Guideline*> guidelines;
  for (const Guideline* g : hb.split(cfg.split))
    if (cfg.guidelines.empty() || std::find(cfg.guidelines.begin(), cfg.guidelines.end(), g->id) != cfg.guidelines.end())
      guidelines.push_back(g);
  for (const auto& id : cfg.guidelines)
    if (!hb.find(id)) hb.get(id);  // throws with a suggestion
  for (const Guideline* g : guidelines)
    if (g->split == "heldout" && !cfg.allow_heldout)
      fail("guideline '" + g->id + "' is held out", "held-out guidelines never enter training data");
  if (guidelines.empty()) fail("no guidelines in split '" + cfg.split + "'");
  const ChatTemplate tmpl(cfg.chat_template, hb.catalog.openai_tools());
  const ChatTemplate teacher_tmpl({"full", 0}, hb.catalog.openai_tools());
  std::unique_ptr<OpenAIClient> teacher;
  if (cfg.teacher.enabled) teacher = std::make_unique<OpenAIClient>(cfg.teacher.client);
  TeacherStats tstats;

  std::vector<json> train, val;
  std::vector<std::pair<std::string, std::string>> trained_texts;
  std::map<std::string, size_t> tools_used, branch_counts;
  json per_guideline = json::object();
  size_t episodes = 0, expert_success = 0;
  const int n_val = static_cast<int>(std::round(cfg.val_fraction * cfg.seeds_per_guideline));

  // The base seeds' examinations are independent: scan them on `workers` threads first (the expert and the
  // simulator are per episode), then assemble in guideline/seed order so the output never depends on it.
  // Value augmentation: a share of the training episodes runs on a copy of its guideline with redrawn
  // numbers (text and annotation together), a `structure` share of those on a restructured workflow too (its
  // steps borrowed from the other training guidelines of the build); the copies live here for the whole build.
  std::map<std::pair<std::string, uint64_t>, std::pair<Guideline, json>> redrawn;
  std::map<std::pair<std::string, uint64_t>, json> restructured;
  const std::vector<const Guideline*> donors = hb.split("train");
  auto episode_guideline = [&](const Guideline* g, uint64_t seed) -> const Guideline* {
    if (g->split != "train" || !augment_episode(cfg.augment, g->id, seed)) return g;
    auto key = std::make_pair(g->id, seed);
    auto it = redrawn.find(key);
    if (it == redrawn.end()) {
      std::vector<ValueChange> changes;
      Guideline copy = *g;
      if (restructure_episode(cfg.augment, g->id, seed)) {
        std::vector<std::string> steps_changed;
        copy = augment_structure(*g, donors, hb.catalog, seed, &steps_changed);
        if (!steps_changed.empty()) restructured[key] = steps_changed;  // a guideline with nothing to change stays itself
      }
      copy = augment_values(copy, hb.catalog, seed, cfg.augment.spread, &changes);
      json ch = json::array();
      for (const auto& c : changes) ch.push_back({{"step", c.step}, {"key", c.key}, {"from", c.from}, {"to", c.to}});
      it = redrawn.emplace(key, std::make_pair(std::move(copy), std::move(ch))).first;
    }
    return &it->second.first;
  };
  ProgressBar bar("dataset", static_cast<long>(guidelines.size()) * cfg.seeds_per_guideline);
  long done = 0;
  const size_t per_g = static_cast<size_t>(cfg.seeds_per_guideline);
  std::vector<std::pair<const Guideline*, uint64_t>> base_jobs;
  for (const Guideline* g : guidelines)
    for (size_t k = 0; k < per_g; ++k) base_jobs.emplace_back(episode_guideline(g, cfg.first_seed + k), cfg.first_seed + k);
  std::vector<rt::ScanOutcome> scanned = scan_parallel(hb, base_jobs, cfg.workers, [&](const Guideline& g) {
    bar.update(++done, g.id);
  });
  for (size_t gi = 0; gi < guidelines.size(); ++gi) {
    const Guideline* g = guidelines[gi];
    std::set<std::string> seen_branches;
    size_t g_success = 0, g_kept = 0;
    const auto possible = possible_branches(*g);
    size_t g_topup = 0;
    std::map<uint64_t, rt::ScanOutcome> topped;
    for (int i = 0; i < cfg.seeds_per_guideline + cfg.coverage_top_up_seeds; ++i) {
      const bool top_up = i >= cfg.seeds_per_guideline;
      if (top_up && std::all_of(possible.begin(), possible.end(), [&](const std::string& b) { return seen_branches.count(b) > 0; })) break;
      const uint64_t seed = cfg.first_seed + static_cast<uint64_t>(i);
      const std::string query = g->queries[seed % g->queries.size()];
      if (top_up && topped.count(seed) == 0) {  // the next `workers` top-up seeds at once
        std::vector<std::pair<const Guideline*, uint64_t>> jobs;
        for (int k = 0; k < cfg.workers && i + k < cfg.seeds_per_guideline + cfg.coverage_top_up_seeds; ++k)
          jobs.emplace_back(episode_guideline(g, seed + static_cast<uint64_t>(k)), seed + static_cast<uint64_t>(k));
        std::vector<rt::ScanOutcome> outs = scan_parallel(hb, jobs, cfg.workers, [](const Guideline&) {});
        for (size_t k = 0; k < jobs.size(); ++k) topped[jobs[k].second] = std::move(outs[k]);
      }
      const rt::ScanOutcome& out = top_up ? topped.at(seed) : scanned[gi * per_g + static_cast<size_t>(i)];
      const bool success = out.success.success;
      if (!top_up) {
        ++episodes;
        expert_success += success;
        g_success += success;
      }
      if (cfg.only_successful && !success) continue;

      TraceEpisode ep;
      ep.id = g->id + "/s" + std::to_string(seed);
      ep.guideline = g->id;
      ep.split = g->split;
      ep.seed = seed;
      ep.query = query;
      const Guideline* eg = episode_guideline(g, seed);
      ep.guideline_text = eg->render();
      if (eg != g) ep.values_redrawn = redrawn.at({g->id, seed}).second;
      if (restructured.count({g->id, seed})) ep.structure_changed = restructured.at({g->id, seed});
      ep.tools = hb.catalog.openai_tools();
      ep.success = success;
      GuidelineWorkflow wf(*eg);
      ObservationVars vars;
      StepDecision d = wf.start(vars);
      for (const rt::StepRecord& rec : out.episode.history.steps) {
        if (!rec.call) fail("the expert produced an unparseable response on " + ep.id);
        TraceTurn t;
        t.response = rec.response;
        t.call = *rec.call;
        t.observation = rec.observation;
        t.guideline_step = d.step >= 0 ? eg->steps[static_cast<size_t>(d.step)].id : "";
        t.branch = d.step >= 0 ? branch_label(*eg, d) : "linear";
        t.source = "expert";
        ep.turns.push_back(t);
        if (rec.result.is_object() && rec.result.value("status", "") == "ok" && rec.result.contains("observes"))
          for (const auto& [k, v] : rec.result["observes"].items()) vars[k] = v;
        d = wf.advance(vars);
      }
      // coverage top-up: beyond the base seeds, keep only episodes that take a branch not seen yet
      std::set<std::string> ep_branches;
      for (const auto& t : ep.turns)
        for (const auto& b : text::split(t.branch, '+'))
          if (b != "linear") ep_branches.insert(b);
      if (top_up) {
        bool adds = false;
        for (const auto& b : ep_branches) adds = adds || (possible.count(b) && !seen_branches.count(b));
        if (!adds) continue;
        ++g_topup;
      }
      ++g_kept;
      for (const auto& t : ep.turns) {
        ++tools_used[t.call.name];
        for (const auto& b : text::split(t.branch, '+'))
          if (b != "linear") ++branch_counts[b];
      }
      seen_branches.insert(ep_branches.begin(), ep_branches.end());
      if (cfg.augment.names && eg != g && !ep.turns.empty()) {
        // A relabelling may put a held-out name into words the held-out text also uses ("the common iliac
        // artery on the right side"): such a draw is refused and redrawn, and after eight tries the episode
        // keeps its own names, so the leakage check below still passes.
        const TraceEpisode original = ep;
        ep.names_relabelled = json::array();
        for (uint64_t attempt = 0; attempt < 8; ++attempt) {
          TraceEpisode trial = original;
          std::vector<NameChange> renamed;
          relabel_names(trial, hb.catalog, seed + attempt * 7919u, &renamed);
          const std::string text = tmpl.render_prompt(trial.prompt_before(trial.turns.size() - 1)) + tmpl.render_target(trial.turns.back().response);
          if (!check_leakage({{trial.id, text}}, hb.split("heldout")).ok()) continue;
          ep = std::move(trial);
          ep.names_relabelled = json::array();
          for (const auto& c : renamed) ep.names_relabelled.push_back({{"from", c.from}, {"to", c.to}});
          break;
        }
      }
      if (teacher) {
        std::vector<json> requests;
        for (size_t k = 0; k < ep.turns.size(); ++k) requests.push_back(teacher_tmpl.openai_messages(ep.prompt_before(k)));
        const auto replies = teacher->chat_many(requests, hb.catalog.openai_tools());
        for (size_t k = 0; k < ep.turns.size(); ++k) {
          ++tstats.requested;
          if (!replies[k].ok) {
            ++tstats.request_failures;
            continue;
          }
          const TeacherJudgement j = judge_teacher_response(replies[k].text, ep.turns[k].call, hb.catalog);
          tstats.add(j.verdict);
          if (j.verdict != TeacherVerdict::Rejected) {
            ep.turns[k].response = j.response;
            ep.turns[k].source = "teacher";
          }
        }
      }
      auto records = episode_records(ep, tmpl);
      const bool is_val = !top_up && i >= cfg.seeds_per_guideline - n_val;
      if (!is_val && !ep.turns.empty())
        trained_texts.emplace_back(ep.id, tmpl.render_prompt(ep.prompt_before(ep.turns.size() - 1)) + tmpl.render_target(ep.turns.back().response));
      auto& dst = is_val ? val : train;
      for (auto& r : records) dst.push_back(std::move(r));
    }
    json missing = json::array();
    for (const auto& b : possible)
      if (!seen_branches.count(b)) missing.push_back(b);
    per_guideline[g->id] = {{"episodes", cfg.seeds_per_guideline}, {"kept", g_kept}, {"expert_success", g_success}, {"top_up_episodes", g_topup},
                            {"branches_possible", possible.size()}, {"branches_covered", possible.size() - missing.size()},
                            {"branches_missing", missing}};
  }
  bar.finish();

  // Rehearsal: generic tool-use episodes, each a freshly drawn task, keep the base's skill of copying names and
  // numbers from whatever instructions it reads while the traces add the domain (nothing here is ultrasound).
  if (cfg.synthetic_episodes > 0) {
    SyntheticTaskGenerator gen(SyntheticTaskConfig{});
    std::mt19937_64 rng(cfg.synthetic_seed);
    for (int i = 0; i < cfg.synthetic_episodes; ++i) {
      const SyntheticTask task = gen.generate(rng);
      const std::string id = "synthetic/r" + std::to_string(i);
      const TraceEpisode ep = gen.run_episode(task, cfg.synthetic_seed * 1000003 + static_cast<uint64_t>(i), id);
      const ChatTemplate stmpl(cfg.chat_template, task.tools_openai);
      auto records = episode_records(ep, stmpl);
      if (records.empty()) continue;
      const TraceExample last = parse_record(records.back(), id);
      trained_texts.emplace_back(id, stmpl.render_prompt(last.prompt) + stmpl.render_target(last.response));
      for (auto& r : records) train.push_back(std::move(r));
    }
  }

  const LeakageReport leak = check_leakage(trained_texts, hb.split("heldout"));
  json tools = json::object();
  for (const auto& kv : tools_used) tools[kv.first] = kv.second;
  json missing_tools = json::array();
  for (const auto& name : hb.catalog.names())
    if (!tools_used.count(name)) missing_tools.push_back(name);
  json branches = json::object();
  for (const auto& kv : branch_counts) branches[kv.first] = kv.second;

  DatasetReport rep;
  rep.episodes = episodes;
  rep.train_records = train.size();
  rep.val_records = val.size();
  rep.manifest = {{"format", "russ-trace-v1"},
                  {"template", tmpl.version()},
                  {"catalog_version", hb.catalog.version()},
                  {"guidelines", json::array()},
                  {"episodes", episodes},
                  {"expert_success_rate", episodes ? static_cast<double>(expert_success) / static_cast<double>(episodes) : 0.0},
                  {"records", {{"train", train.size()}, {"val", val.size()}}},
                  {"tools", tools},
                  {"tools_missing", missing_tools},
                  {"branches", branches},
                  {"per_guideline", per_guideline},
                  {"teacher", cfg.teacher.enabled ? tstats.to_json() : json(nullptr)},
                  {"synthetic_episodes", cfg.synthetic_episodes},
                  {"augment", {{"fraction", cfg.augment.fraction}, {"spread", cfg.augment.spread}, {"names", cfg.augment.names}, {"structure", cfg.augment.structure}, {"redrawn_guideline_copies", redrawn.size()}, {"restructured_guideline_copies", restructured.size()}}},
                  {"leakage", leak.to_json()}};
  for (const Guideline* g : guidelines) rep.manifest["guidelines"].push_back(g->id);

  // Everything is serialised before the first file is written, so a failure here (a value that does not dump)
  // leaves no partial dataset directory behind; only the leakage refusal below writes on purpose (its manifest).
  const std::string config_text = to_json(cfg).dump(2) + "\n", manifest_text = rep.manifest.dump(2) + "\n";
  const std::string train_text = leak.ok() ? jsonl(train) : "", val_text = leak.ok() ? jsonl(val) : "";
  make_dirs(out_dir);
  write_file_atomic(out_dir + "/config.json", config_text);
  write_file_atomic(out_dir + "/manifest.json", manifest_text);
  if (!leak.ok()) {
    fail(Location{out_dir + "/manifest.json"}, "leakage check failed: " + std::to_string(leak.leaks.size()) + " training episode(s) quote held-out text, e.g. '" +
                                                    leak.leaks[0].ngram + "' from " + leak.leaks[0].guideline,
         "the dataset was not written; see the manifest's leakage section");
  }
  write_file_atomic(out_dir + "/train.jsonl", train_text);
  write_file_atomic(out_dir + "/val.jsonl", val_text);
  write_file_atomic(out_dir + "/stats.json", dataset_stats(out_dir).dump(2) + "\n");
  return rep;
}

json dataset_stats(const std::string& dir) {
  json out = json::object();
  for (const char* part : {"train", "val"}) {
    const std::string path = dir + "/" + part + ".jsonl";
    if (!file_exists(path)) continue;
    std::istringstream in(read_file(path));
    std::string line;
    size_t n = 0, lineno = 0, prompt_chars = 0, target_chars = 0, target_words = 0;
    std::set<std::string> episodes;
    std::map<std::string, size_t> tools, branches, sources, guidelines;
    while (std::getline(in, line)) {
      ++lineno;
      if (text::trim(line).empty()) continue;
      json rec;
      try {
        rec = json::parse(line);
      } catch (const json::parse_error&) {
        fail(Location{path, static_cast<int>(lineno)}, "not a JSON record");
      }
      const TraceExample ex = parse_record(rec, path + ":" + std::to_string(lineno));
      ++n;
      episodes.insert(ex.episode_id);
      ++tools[ex.call.name];
      for (const auto& b : text::split(ex.metadata.value("branch", "linear"), '+')) ++branches[b];
      ++sources[ex.metadata.value("source", "?")];
      ++guidelines[ex.metadata.value("guideline", "?")];
      for (const auto& t : ex.prompt.history) prompt_chars += t.response.size() + t.observation.size();
      prompt_chars += ex.prompt.guideline.size() + ex.prompt.query.size();
      target_chars += ex.response.size();
      target_words += text::words(ex.response).size();
    }
    auto obj = [](const std::map<std::string, size_t>& m) {
      json j = json::object();
      for (const auto& kv : m) j[kv.first] = kv.second;
      return j;
    };
    out[part] = {{"examples", n},
                 {"episodes", episodes.size()},
                 {"mean_prompt_chars", n ? static_cast<double>(prompt_chars) / static_cast<double>(n) : 0.0},
                 {"mean_target_chars", n ? static_cast<double>(target_chars) / static_cast<double>(n) : 0.0},
                 {"target_words", target_words},
                 {"tools", obj(tools)},
                 {"branches", obj(branches)},
                 {"sources", obj(sources)},
                 {"guidelines", obj(guidelines)}};
  }
  if (out.empty()) fail(Location{dir}, "no train.jsonl or val.jsonl here", "is this a dataset directory made by `russ dataset build`?");
  return out;
}

}  // namespace russ
