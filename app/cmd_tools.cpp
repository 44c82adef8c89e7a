// russ tools — print the tool catalog (OpenAI function schemas plus the reward's scoring metadata).
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/text.h"
#include "reward/catalog.h"

namespace russ::app {

static void print_tools(bool as_json) {
  const ToolCatalog cat = ToolCatalog::load(handbook_dir() + "/tools.json");
  if (as_json) {
    std::cout << cat.to_json().dump(2) << "\n";
    return;
  }
  for (const auto& t : cat.tools()) {
    std::printf("%s%s\n  %s\n", t.name.c_str(), t.terminal ? " (terminal)" : "", t.description.c_str());
    for (const auto& kv : t.parameters.properties) {
      const Schema& p = kv.second;
      const bool req = std::find(t.parameters.required.begin(), t.parameters.required.end(), kv.first) != t.parameters.required.end();
      std::string extra;
      if (!p.enum_values.empty()) {
        std::vector<std::string> e;
        for (const auto& v : p.enum_values) e.push_back(v.is_string() ? v.get<std::string>() : v.dump());
        extra = " one of {" + text::join(e, ", ") + "}";
      }
      if (p.minimum || p.maximum)
        extra += " in [" + (p.minimum ? text::fmt_num(*p.minimum) : "-inf") + ", " + (p.maximum ? text::fmt_num(*p.maximum) : "inf") + "]";
      std::string score = "not scored";
      if (const ScoredKey* k = t.scored(kv.first)) {
        score = "weight " + text::fmt_num(k->weight) + ", " + match_kind_name(k->match);
        if (k->match == MatchKind::Numeric) score += " ±" + text::fmt_num(k->tolerance);
      }
      std::printf("    %-18s %-7s %s%s  [%s]\n", kv.first.c_str(), p.type.c_str(), req ? "required" : "optional",
                  extra.c_str(), score.c_str());
    }
    if (!t.observes.empty()) {
      std::vector<std::string> obs;
      for (const auto& o : t.observes) obs.push_back(o.first + ":" + (o.second.type == "enum" ? "{" + text::join(o.second.values, "|") + "}" : o.second.type));
      std::printf("    observes: %s\n", text::join(obs, ", ").c_str());
    }
  }
}

void register_tools(CLI::App& app) {
  auto* t = app.add_subcommand("tools", "Print the tool catalog with the reward's scoring metadata");
  static bool as_json = false;
  t->add_flag("--json", as_json, "Print the catalog as JSON (OpenAI function form plus scoring and observations)");
  t->callback([] { print_tools(as_json); });
}

}  // namespace russ::app
