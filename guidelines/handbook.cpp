// Handbook loading and whole-handbook validation (ids, splits, held-out overlap).
#include "guidelines/handbook.h"

#include <filesystem>
#include <map>

#include "common/files.h"
#include "common/text.h"
#include "guidelines/overlap.h"

namespace russ {

namespace {

std::vector<std::string> guideline_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const char* split : {"train", "heldout"}) {
    const std::string d = dir + "/" + split;
    if (!is_directory(d)) continue;
    for (const auto& f : list_files(d, {".yaml", ".yml"})) out.push_back(f);
  }
  return out;
}

// Parses files into guidelines, collecting diagnostics (including YAML syntax errors).
std::vector<Guideline> parse_files(const std::vector<std::string>& files, const ToolCatalog& catalog,
                                   std::vector<Diagnostic>& diags) {
  std::vector<Guideline> out;
  for (const auto& f : files) {
    try {
      const Document doc = load_document(f);
      if (auto g = parse_guideline(doc, catalog, diags)) out.push_back(std::move(*g));
    } catch (const Error& e) {
      diags.push_back({e.where(), e.bare_message()});
    }
  }
  return out;
}

void check_overlap(const std::vector<Guideline>& train, const std::vector<Guideline>& heldout, std::vector<Diagnostic>& diags) {
  NgramIndex index(kHeldoutOverlapNgram);
  for (const auto& g : train)
    for (const auto& seg : g.visible_segments()) index.add(g.id, seg);
  for (const auto& h : heldout) {
    auto report = [&](const std::string& what, const std::string& text, const Location& loc) {
      const auto hits = index.find(text);
      if (hits.empty()) return;
      diags.push_back({loc, "held-out " + what + " repeats training content: \"" + hits.front().ngram +
                                "\" also appears in training guideline '" + hits.front().source + "'" +
                                (hits.size() > 1 ? " (+" + std::to_string(hits.size() - 1) + " more shared " +
                                                       std::to_string(kHeldoutOverlapNgram) + "-word phrases)"
                                                 : "") +
                                "; rephrase it"});
    };
    report("title", h.title, Location{h.file, 0, 0, "/title"});
    for (size_t i = 0; i < h.steps.size(); ++i)
      report("step '" + h.steps[i].id + "'", h.steps[i].text, Location{h.file, h.steps[i].line, 0, "/steps/" + std::to_string(i)});
    for (size_t i = 0; i < h.queries.size(); ++i)
      report("query", h.queries[i], Location{h.file, 0, 0, "/queries/" + std::to_string(i)});
  }
}

void check_ids(const std::vector<Guideline>& gs, std::vector<Diagnostic>& diags) {
  std::map<std::string, std::string> seen;
  for (const auto& g : gs) {
    auto [it, fresh] = seen.emplace(g.id, g.file);
    if (!fresh) diags.push_back({Location{g.file, 0, 0, "/id"}, "guideline id '" + g.id + "' is also used by " + it->second});
  }
}

std::vector<Guideline> by_split(const std::vector<Guideline>& gs, const std::string& split) {
  std::vector<Guideline> out;
  for (const auto& g : gs)
    if (g.split == split) out.push_back(g);
  return out;
}

}  // namespace

// Loads the catalog and every guideline of `dir`, appending every problem to `rep`.
static std::vector<Guideline> load_checked(const std::string& dir, ToolCatalog& catalog, ValidationReport& rep) {
  try {
    catalog = ToolCatalog::load(dir + "/tools.json");
  } catch (const Error& e) {
    rep.errors.push_back({e.where(), e.bare_message()});
    return {};
  }
  const auto files = guideline_files(dir);
  rep.files = files.size() + 1;
  if (files.empty()) rep.errors.push_back({Location{dir}, "no guideline files in train/ or heldout/"});
  auto gs = parse_files(files, catalog, rep.errors);
  check_ids(gs, rep.errors);
  check_overlap(by_split(gs, "train"), by_split(gs, "heldout"), rep.errors);
  return gs;
}

ValidationReport validate_handbook(const std::string& dir) {
  ValidationReport rep;
  ToolCatalog catalog;
  load_checked(dir, catalog, rep);
  return rep;
}

ValidationReport validate_guideline_files(const std::vector<std::string>& paths, const std::string& handbook_dir) {
  ValidationReport rep;
  rep.files = paths.size();
  if (paths.empty()) {
    rep.errors.push_back({Location{}, "no guideline files to validate"});
    return rep;
  }
  const ToolCatalog catalog = ToolCatalog::load(handbook_dir + "/tools.json");
  auto gs = parse_files(paths, catalog, rep.errors);
  // Training reference for the overlap check: the handbook's train split plus any training files given.
  std::vector<Diagnostic> ignored;
  std::vector<Guideline> train = parse_files(guideline_files(handbook_dir), catalog, ignored);
  train = by_split(train, "train");
  std::map<std::string, bool> given;
  for (const auto& g : gs) given[std::filesystem::absolute(g.file).lexically_normal().string()] = true;
  std::vector<Guideline> train_ref;
  for (const auto& t : train)
    if (!given.count(std::filesystem::absolute(t.file).lexically_normal().string())) train_ref.push_back(t);
  for (const auto& g : by_split(gs, "train")) train_ref.push_back(g);
  check_ids(gs, rep.errors);
  check_overlap(train_ref, by_split(gs, "heldout"), rep.errors);
  return rep;
}

Handbook Handbook::load(const std::string& dir) {
  if (!is_directory(dir))
    fail(Location{dir}, "handbook directory not found", "pass --handbook DIR or set RUSS_HANDBOOK");
  Handbook hb;
  hb.dir = dir;
  ValidationReport rep;
  hb.guidelines = load_checked(dir, hb.catalog, rep);
  if (!rep.ok()) {
    std::string msg = "the handbook has " + std::to_string(rep.errors.size()) + " problem(s):";
    for (size_t i = 0; i < rep.errors.size() && i < 20; ++i) msg += "\n  " + rep.errors[i].str();
    fail(Location{dir}, msg, "run `russ guidelines validate` for the full list");
  }
  return hb;
}

const Guideline* Handbook::find(const std::string& id) const {
  for (const auto& g : guidelines)
    if (g.id == id) return &g;
  return nullptr;
}

const Guideline& Handbook::get(const std::string& id) const {
  if (const Guideline* g = find(id)) return *g;
  std::vector<std::string> ids;
  for (const auto& g : guidelines) ids.push_back(g.id);
  fail("no guideline with id '" + id + "'" + text::did_you_mean(id, ids), "list them with `russ guidelines list`");
}

std::vector<const Guideline*> Handbook::split(const std::string& name) const {
  if (name != "train" && name != "heldout" && name != "all")
    fail("unknown split '" + name + "'", "use train, heldout or all");
  std::vector<const Guideline*> out;
  for (const auto& g : guidelines)
    if (name == "all" || g.split == name) out.push_back(&g);
  return out;
}

}  // namespace russ
