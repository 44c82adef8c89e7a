// russ guidelines list|show|validate|search|retrieval-eval — the scanning handbook from the command line.
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "guidelines/handbook.h"
#include "guidelines/retrieval.h"

namespace russ::app {

namespace {

nlohmann::json guideline_summary(const Guideline& g) {
  return {{"id", g.id}, {"split", g.split}, {"title", g.title}, {"organ", g.organ}, {"side", g.side},
          {"steps", g.steps.size()}, {"queries", g.queries.size()}, {"file", g.file}};
}

nlohmann::json guideline_full(const Guideline& g) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : g.steps) {
    nlohmann::json j = {{"id", s.id}, {"text", s.text}, {"call", s.call.to_json()}, {"optional", s.optional}};
    if (s.when) j["when"] = s.when->source();
    if (s.then) {
      j["then"] = {{"goto", s.then->step}, {"max", s.then->max}};
      if (s.then->when) j["then"]["when"] = s.then->when->source();
    }
    steps.push_back(j);
  }
  nlohmann::json j = guideline_summary(g);
  j["patient_position"] = g.patient_position;
  j["queries"] = g.queries;
  j["keywords"] = g.keywords;
  j["steps"] = steps;
  return j;
}

void cmd_list(bool as_json, const std::string& split) {
  const Handbook hb = Handbook::load(handbook_dir());
  const auto gs = hb.split(split);
  if (as_json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto* g : gs) a.push_back(guideline_summary(*g));
    std::cout << a.dump(2) << "\n";
    return;
  }
  std::printf("%-28s %-8s %-20s %-8s %5s  %s\n", "ID", "SPLIT", "ORGAN", "SIDE", "STEPS", "TITLE");
  for (const auto* g : gs)
    std::printf("%-28s %-8s %-20s %-8s %5zu  %s\n", g->id.c_str(), g->split.c_str(), g->organ.c_str(), g->side.c_str(),
                g->steps.size(), g->title.c_str());
}

void cmd_show(const std::string& id, bool as_json) {
  const Handbook hb = Handbook::load(handbook_dir());
  const Guideline& g = hb.get(id);
  if (as_json) {
    std::cout << guideline_full(g).dump(2) << "\n";
    return;
  }
  std::printf("%s  [%s]  organ=%s side=%s position=%s\n%s\n", g.id.c_str(), g.split.c_str(), g.organ.c_str(),
              g.side.c_str(), g.patient_position.c_str(), g.file.c_str());
  std::printf("\nWhat the agent sees:\n%s\nAnnotations (never shown to the model):\n", g.render().c_str());
  for (size_t i = 0; i < g.steps.size(); ++i) {
    const auto& s = g.steps[i];
    std::printf("%2zu. [%s] %s %s", i + 1, s.id.c_str(), s.call.name.c_str(), s.call.arguments.dump().c_str());
    if (s.when) std::printf("  when: %s", s.when->source().c_str());
    if (s.then)
      std::printf("  then: goto %s%s (max %d)", s.then->step.c_str(),
                  s.then->when ? (" when " + s.then->when->source()).c_str() : "", s.then->max);
    if (s.optional) std::printf("  (optional)");
    std::printf("\n");
  }
  std::printf("\nExample queries:\n");
  for (const auto& q : g.queries) std::printf("  - %s\n", q.c_str());
}

int cmd_validate(const std::vector<std::string>& paths) {
  ValidationReport rep;
  if (paths.empty()) {
    rep = validate_handbook(handbook_dir());
  } else {
    std::vector<std::string> files, empty_dirs;
    for (const auto& p : paths) {
      if (is_directory(p)) {
        const auto found = list_files_recursive(p, {".yaml", ".yml"});
        if (found.empty()) empty_dirs.push_back(p);
        files.insert(files.end(), found.begin(), found.end());
      } else {
        files.push_back(p);
      }
    }
    rep = validate_guideline_files(files, handbook_dir());
    for (const auto& d : empty_dirs) rep.errors.push_back({Location{d}, "no guideline files (.yaml, .yml) in this directory"});
  }
  for (const auto& d : rep.errors) std::fprintf(stderr, "%s\n", d.str().c_str());
  if (!rep.ok()) {
    std::fprintf(stderr, "%zu error(s) in %zu file(s) checked\n", rep.errors.size(), rep.files);
    return 1;
  }
  std::printf("ok: %zu file(s) valid\n", rep.files);
  return 0;
}

void cmd_search(const std::string& query, size_t k, bool as_json) {
  const Handbook hb = Handbook::load(handbook_dir());
  GuidelineRetriever r(hb.split("all"));
  const auto hits = r.search(query, k);
  if (as_json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& h : hits) {
      auto j = guideline_summary(*h.guideline);
      j["score"] = h.score;
      a.push_back(j);
    }
    std::cout << nlohmann::json{{"query", query}, {"hits", a}}.dump(2) << "\n";
    return;
  }
  if (hits.empty()) std::printf("no guideline matches '%s'\n", query.c_str());
  for (const auto& h : hits)
    std::printf("%7.3f  %-28s %s\n", h.score, h.guideline->id.c_str(), h.guideline->title.c_str());
}

void cmd_retrieval_eval(bool as_json) {
  const Handbook hb = Handbook::load(handbook_dir());
  const RetrievalEval ev = evaluate_retrieval(hb.split("all"));
  if (as_json) {
    nlohmann::json misses = nlohmann::json::array();
    for (const auto& m : ev.misses) misses.push_back({{"query", m.query}, {"expected", m.expected}, {"got", m.got}});
    std::cout << nlohmann::json{{"queries", ev.queries}, {"correct", ev.correct}, {"top1_accuracy", ev.accuracy()},
                                {"misses", misses}}.dump(2)
              << "\n";
    return;
  }
  std::printf("retrieval top-1 accuracy: %zu/%zu = %.3f over every example query of %zu guidelines\n", ev.correct,
              ev.queries, ev.accuracy(), hb.guidelines.size());
  for (const auto& m : ev.misses)
    std::printf("  miss: \"%s\" -> %s (expected %s)\n", m.query.c_str(), m.got.empty() ? "(nothing)" : m.got.c_str(),
                m.expected.c_str());
}

}  // namespace

void register_guidelines(CLI::App& app) {
  auto* g = app.add_subcommand("guidelines", "List, show, validate and search the scanning handbook");
  g->require_subcommand(1);

  auto* list = g->add_subcommand("list", "List the guidelines (id, split, title, organ, steps)");
  static bool list_json = false;
  static std::string list_split = "all";
  list->add_flag("--json", list_json, "Print JSON");
  list->add_option("--split", list_split, "train, heldout or all")->check(CLI::IsMember({"train", "heldout", "all"}));
  list->callback([] { cmd_list(list_json, list_split); });

  auto* show = g->add_subcommand("show", "Show one guideline: what the agent sees, and its annotations");
  static std::string show_id;
  static bool show_json = false;
  show->add_option("ID", show_id, "Guideline id")->required();
  show->add_flag("--json", show_json, "Print JSON");
  show->callback([] { cmd_show(show_id, show_json); });

  auto* val = g->add_subcommand("validate", "Validate guideline files (default: the whole handbook); exit 1 on any error");
  static std::vector<std::string> val_paths;
  val->add_option("PATH", val_paths, "Guideline files or directories");
  val->callback([] {
    const int rc = cmd_validate(val_paths);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });

  auto* search = g->add_subcommand("search", "Retrieve the guidelines that best match a request (BM25)");
  static std::string query;
  static size_t k = 3;
  static bool search_json = false;
  search->add_option("QUERY", query, "The user's request, e.g. \"scan the left kidney\"")->required();
  search->add_option("-k,--top", k, "Number of hits")->check(CLI::PositiveNumber);
  search->add_flag("--json", search_json, "Print JSON");
  search->callback([] { cmd_search(query, k, search_json); });

  auto* ev = g->add_subcommand("retrieval-eval", "Measure retrieval top-1 accuracy over every example query");
  static bool ev_json = false;
  ev->add_flag("--json", ev_json, "Print JSON");
  ev->callback([] { cmd_retrieval_eval(ev_json); });
}

}  // namespace russ::app
