// Implementation of the value, name and structure augmentation of training guidelines.
#include "datasets/augment.h"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "common/error.h"
#include "common/text.h"
#include "datasets/trace.h"

namespace russ {

using nlohmann::json;

namespace {

uint64_t fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); }

// Decimals of a number as the guideline writes it: 40 → 0, 2.5 → 1, 0.45 → 2.
int decimals_of(double v) {
  for (int d = 0; d <= 3; ++d) {
    const double p = std::pow(10.0, d);
    if (std::fabs(std::round(v * p) - v * p) < 1e-9) return d;
  }
  return 3;
}

std::string format_value(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Positions where `num` occurs in `s` as a whole number (not part of 140, 4.05 or 1.5e3).
std::vector<size_t> number_positions(const std::string& s, const std::string& num) {
  std::vector<size_t> at;
  for (size_t p = s.find(num); p != std::string::npos; p = s.find(num, p + 1)) {
    const size_t e = p + num.size();
    if (p > 0 && (is_digit(s[p - 1]) || s[p - 1] == '.' || s[p - 1] == '-')) continue;
    if (e < s.size() && (is_digit(s[e]) || (s[e] == '.' && e + 1 < s.size() && is_digit(s[e + 1])))) continue;
    at.push_back(p);
  }
  return at;
}

std::string replace_number(std::string s, const std::string& from, const std::string& to) {
  const auto at = number_positions(s, from);
  for (auto it = at.rbegin(); it != at.rend(); ++it) s.replace(*it, from.size(), to);
  return s;
}

// Upper bound the safety supervisor and the catalog allow for this argument of this call.
double upper_bound(const std::string& key, const ToolCall& call, const ToolSpec* spec) {
  double hi = 1e9;
  if (spec) {
    const json& props = spec->parameters_json.value("properties", json::object());
    if (props.contains(key) && props[key].contains("maximum")) hi = props[key]["maximum"].get<double>();
  }
  if (key.find("force") != std::string::npos) hi = std::min(hi, 24.0);
  if (key == "speed_mm_s" && call.arguments.value("target", "") == "trajectory") hi = std::min(hi, 45.0);
  if (key == "min_confidence") hi = std::min(hi, 0.9);
  return hi;
}

double lower_bound(const std::string& key, const ToolSpec* spec) {
  double lo = 0;
  if (spec) {
    const json& props = spec->parameters_json.value("properties", json::object());
    if (props.contains(key) && props[key].contains("minimum")) lo = props[key]["minimum"].get<double>();
  }
  if (key == "min_confidence") lo = std::max(lo, 0.2);
  return lo;
}

}  // namespace

bool augment_episode(const AugmentConfig& cfg, const std::string& guideline_id, uint64_t seed) {
  if (cfg.fraction <= 0) return false;
  std::mt19937_64 rng(fnv1a(guideline_id + "#pick", seed * 0x9E3779B97F4A7C15ull + 1));
  return uniform01(rng) < cfg.fraction;
}

bool restructure_episode(const AugmentConfig& cfg, const std::string& guideline_id, uint64_t seed) {
  if (cfg.structure <= 0 || !augment_episode(cfg, guideline_id, seed)) return false;
  std::mt19937_64 rng(fnv1a(guideline_id + "#restructure", seed * 0x9E3779B97F4A7C15ull + 3));
  return uniform01(rng) < cfg.structure;
}

Guideline augment_values(const Guideline& g, const ToolCatalog& catalog, uint64_t seed, double spread,
                         std::vector<ValueChange>* changes) {
  Guideline out = g;
  std::mt19937_64 rng(fnv1a(g.id + "#values", seed));
  for (GuidelineStep& st : out.steps) {
    if (!st.call.arguments.is_object()) continue;
    const ToolSpec* spec = catalog.find(st.call.name);
    // The step's numeric arguments as the text writes them; ambiguous ones (two keys with one value, or a
    // value the text states twice or not at all) are left alone.
    std::vector<std::pair<std::string, double>> nums;
    for (auto it = st.call.arguments.begin(); it != st.call.arguments.end(); ++it)
      if (it.value().is_number()) nums.emplace_back(it.key(), it.value().get<double>());
    for (const auto& [key, v] : nums) {
      const int dec = decimals_of(v);
      const std::string text = format_value(v, dec);
      if (number_positions(st.text, text).size() != 1) continue;
      const std::string& name = key;  // a lambda cannot capture a structured binding in C++17 (clang refuses)
      const bool shared = std::count_if(nums.begin(), nums.end(), [&](const auto& o) {
                            return o.first != name && format_value(o.second, decimals_of(o.second)) == text;
                          }) > 0;
      if (shared) continue;
      const double lo = lower_bound(key, spec), hi = upper_bound(key, st.call, spec);
      const ScoredKey* sk = spec ? spec->scored(key) : nullptr;
      const double tol = sk && sk->match == MatchKind::Numeric ? sk->tolerance : 0.0;
      const double p = std::pow(10.0, dec);
      double nv = v;
      for (int attempt = 0; attempt < 32; ++attempt) {
        double c = v * (1.0 - spread + 2.0 * spread * uniform01(rng));
        c = std::round(c * p) / p;
        c = std::clamp(c, lo, hi);
        if (std::fabs(c - v) < 0.5 / p || c <= 0) continue;
        nv = c;
        if (std::fabs(c - v) > tol) break;  // prefer a value the reward tells apart from the original
      }
      if (nv == v) continue;
      const std::string new_text = format_value(nv, dec);
      st.text = replace_number(st.text, text, new_text);
      for (auto it = st.call.arguments.begin(); it != st.call.arguments.end(); ++it)
        if (it.value().is_string()) it.value() = replace_number(it.value().get<std::string>(), text, new_text);
      if (dec == 0 && st.call.arguments[key].is_number_integer()) st.call.arguments[key] = static_cast<int64_t>(nv);
      else st.call.arguments[key] = nv;
      if (changes) changes->push_back({st.id, key, v, nv});
    }
  }
  return out;
}

namespace {

bool word_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// Replaces whole-word occurrences of each key (longest first, one pass, so a→b, b→a swaps work).
std::string replace_words(const std::string& s, const std::vector<std::pair<std::string, std::string>>& map) {
  std::string out;
  size_t i = 0;
  while (i < s.size()) {
    bool hit = false;
    if (i == 0 || !word_char(s[i - 1])) {
      for (const auto& [from, to] : map) {
        if (from.empty() || s.compare(i, from.size(), from) != 0) continue;
        const size_t e = i + from.size();
        if (e < s.size() && word_char(s[e])) continue;
        out += to;
        i = e;
        hit = true;
        break;
      }
    }
    if (!hit) out += s[i++];
  }
  return out;
}

std::string spaced(std::string s) {
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

std::string capitalised(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

std::vector<std::string> enum_of(const ToolCatalog& catalog, const std::string& tool, const std::string& key) {
  std::vector<std::string> out;
  const ToolSpec* spec = catalog.find(tool);
  if (!spec) return out;
  const json& props = spec->parameters_json.value("properties", json::object());
  if (props.contains(key) && props[key].contains("enum"))
    for (const auto& v : props[key]["enum"]) out.push_back(v.get<std::string>());
  return out;
}

}  // namespace

void relabel_names(TraceEpisode& ep, const ToolCatalog& catalog, uint64_t seed, std::vector<NameChange>* changes) {
  // The names this episode uses, by the enum they come from.
  std::map<std::string, std::string> kind_of;  // name → "organ" | "landmark"
  for (const TraceTurn& t : ep.turns) {
    if (!t.call.arguments.is_object()) continue;
    for (const char* key : {"organ", "start", "end"}) {
      if (!t.call.arguments.contains(key) || !t.call.arguments[key].is_string()) continue;
      if (t.call.name != "plan_trajectory" && !(t.call.name == "refine_trajectory" && std::string(key) == "organ")) continue;
      kind_of[t.call.arguments[key].get<std::string>()] = std::string(key) == "organ" ? "organ" : "landmark";
    }
  }
  if (kind_of.empty()) return;
  const std::vector<std::string> organs = enum_of(catalog, "plan_trajectory", "organ");
  const std::vector<std::string> landmarks = enum_of(catalog, "plan_trajectory", "start");
  std::mt19937_64 rng(fnv1a(ep.guideline + "#names", seed));
  std::set<std::string> taken;
  for (const auto& kv : kind_of) taken.insert(kv.first);
  std::vector<std::pair<std::string, std::string>> map;  // (from, to) in every written form
  for (const auto& [name, kind] : kind_of) {
    std::vector<std::string> pool;
    for (const auto& c : kind == "organ" ? organs : landmarks)
      if (!taken.count(c)) pool.push_back(c);
    if (pool.empty()) continue;
    const std::string to = pool[static_cast<size_t>(rng() % pool.size())];
    taken.insert(to);
    if (changes) changes->push_back({name, to});
    map.emplace_back(name, to);
    if (spaced(name) != name) map.emplace_back(spaced(name), spaced(to));
    map.emplace_back(capitalised(spaced(name)), capitalised(spaced(to)));
  }
  std::sort(map.begin(), map.end(), [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  ep.guideline_text = replace_words(ep.guideline_text, map);
  ep.query = replace_words(ep.query, map);
  for (TraceTurn& t : ep.turns) {
    t.response = replace_words(t.response, map);
    t.observation = replace_words(t.observation, map);
    for (auto it = t.call.arguments.begin(); it != t.call.arguments.end(); ++it)
      if (it.value().is_string()) it.value() = replace_words(it.value().get<std::string>(), map);
  }
}

namespace {

// Where a step kind sits in an examination, for placing a borrowed step among the guideline's own.
int stage_rank(const std::string& id) {
  static const std::vector<std::string> order = {"prone",   "capture", "plan",    "arm",    "arms",   "reassure",
                                                 "relax",   "breath",  "sweep",   "release", "still", "contact",
                                                 "refine",  "shadow",  "reposition", "done", "give_up"};
  const auto it = std::find(order.begin(), order.end(), id);
  return it == order.end() ? -1 : static_cast<int>(it - order.begin());
}

// The organ as guideline prose writes it.
std::string organ_words(const std::string& organ) { return organ == "ivc" ? "IVC" : spaced(organ); }

// The steps a restructured copy may borrow from another training guideline (and the one that comes with it).
const std::map<std::string, std::string>& borrowable() {
  static const std::map<std::string, std::string> m = {{"arm", ""},     {"reassure", ""}, {"relax", ""},
                                                       {"still", ""},   {"contact", ""},  {"refine", ""},
                                                       {"shadow", ""},  {"reposition", ""}, {"breath", "release"}};
  return m;
}

// Does every value the reward scores as stated in the text appear in it (the validator's rule)?
bool states_its_values(const GuidelineStep& st, const ToolCatalog& catalog) {
  const ToolSpec* spec = catalog.find(st.call.name);
  if (!spec || !st.call.arguments.is_object()) return false;
  for (const auto& k : spec->scoring) {
    if (!k.mentioned || !st.call.arguments.contains(k.key)) continue;
    const json& v = st.call.arguments[k.key];
    if (v.is_string() && !text::names_identifier(st.text, v.get<std::string>())) return false;
    if (v.is_number() && !text::states_number(text::lower(st.text), v.get<double>())) return false;
  }
  return true;
}

// A donor's step rewritten for `g`: its organ named as g's, in the text, the call and the spoken message.
std::optional<GuidelineStep> adopt(const GuidelineStep& s, const Guideline& donor, const Guideline& g,
                                   const ToolCatalog& catalog) {
  GuidelineStep st = s;
  const std::vector<std::pair<std::string, std::string>> map = {
      {organ_words(donor.organ), organ_words(g.organ)},
      {capitalised(organ_words(donor.organ)), capitalised(organ_words(g.organ))},
      {donor.organ, g.organ}};
  st.text = replace_words(st.text, map);
  if (st.call.arguments.contains("organ")) st.call.arguments["organ"] = g.organ;
  for (auto it = st.call.arguments.begin(); it != st.call.arguments.end(); ++it)
    if (it.value().is_string() && it.key() != "organ") it.value() = replace_words(it.value().get<std::string>(), map);
  // A side the donor names and g does not ("the left kidney" in a right-sided examination) would contradict g.
  if (donor.side != g.side && (donor.side == "left" || donor.side == "right") &&
      text::contains_whole_word(text::lower(st.text), donor.side))
    return std::nullopt;
  if (!states_its_values(st, catalog)) return std::nullopt;
  st.line = 0;
  return st;
}

}  // namespace

Guideline augment_structure(const Guideline& g, const std::vector<const Guideline*>& donors, const ToolCatalog& catalog,
                            uint64_t seed, std::vector<std::string>* changes) {
  std::mt19937_64 rng(fnv1a(g.id + "#structure", seed));
  std::set<std::string> targets;  // steps some jump goes to: dropping one would leave its jump nowhere
  for (const auto& st : g.steps)
    if (st.then) targets.insert(st.then->step);
  const std::set<std::string> core = {"capture", "plan", "sweep"};
  const bool prone_exam = g.patient_position != "supine" || g.step_index("prone") >= 0;

  Guideline out = g;
  std::vector<std::string> log;
  for (int attempt = 0; attempt < 8 && log.empty(); ++attempt) {
    out.steps.clear();
    for (const auto& st : g.steps) {
      const bool droppable = !st.terminal && !core.count(st.id) && !targets.count(st.id) && stage_rank(st.id) >= 0;
      if (droppable && uniform01(rng) < 0.3) {
        log.push_back("dropped " + st.id);
        continue;
      }
      out.steps.push_back(st);
    }
    // Borrow: per step kind g lacks, one donor's version, with probability 0.3.
    std::map<std::string, std::vector<std::pair<const Guideline*, size_t>>> offers;
    for (const Guideline* d : donors) {
      if (d->id == g.id) continue;
      for (size_t k = 0; k < d->steps.size(); ++k)
        if (borrowable().count(d->steps[k].id) && g.step_index(d->steps[k].id) < 0) offers[d->steps[k].id].emplace_back(d, k);
    }
    for (const auto& [id, list] : offers) {
      if (uniform01(rng) >= 0.3) continue;
      if (id == "reposition" && prone_exam) continue;  // turning a prone patient onto the side ends the prone scan
      // "no breath hold is needed" and a breath hold before every sweep contradict each other
      if ((id == "relax" && out.step_index("breath") >= 0) || (id == "breath" && out.step_index("relax") >= 0)) continue;
      const auto [d, k] = list[static_cast<size_t>(rng() % list.size())];
      std::vector<GuidelineStep> adopted;
      auto first = adopt(d->steps[k], *d, g, catalog);
      if (!first) continue;
      adopted.push_back(*first);
      const std::string companion = borrowable().at(id);
      if (!companion.empty()) {
        const int c = d->step_index(companion);
        if (c >= 0) {
          auto second = adopt(d->steps[static_cast<size_t>(c)], *d, g, catalog);
          if (!second) continue;
          adopted.push_back(*second);
        }
      }
      bool ok = true;
      for (const auto& st : adopted) {
        if (out.step_index(st.id) >= 0) ok = false;
        if (st.then && st.then->step != st.id && out.step_index(st.then->step) < 0) ok = false;
      }
      if (!ok) continue;
      for (const auto& st : adopted) {
        const int r = stage_rank(st.id);
        size_t pos = out.steps.size();
        for (size_t i = 0; i < out.steps.size(); ++i) {
          const int ri = stage_rank(out.steps[i].id);
          if (out.steps[i].terminal || (ri >= 0 && ri > r)) {
            pos = i;
            break;
          }
        }
        out.steps.insert(out.steps.begin() + static_cast<long>(pos), st);
        log.push_back("borrowed " + st.id + " from " + d->id);
      }
    }
  }
  for (const auto& st : out.steps)
    if (st.then && out.step_index(st.then->step) < 0)
      fail("restructured guideline '" + g.id + "' jumps from step '" + st.id + "' to missing step '" + st.then->step + "'",
           "this is a bug in augment_structure");
  if (changes) *changes = log;
  return out;
}

}  // namespace russ
