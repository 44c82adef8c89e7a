// russ reward score — score a raw model response against a reference call with the dense reward (eq. 1–4).
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/files.h"
#include "common/source_map.h"
#include "reward/catalog.h"
#include "reward/dense_reward.h"

namespace russ::app {

static void score(const std::string& ref_path, const std::string& pred_path) {
  const ToolCatalog cat = ToolCatalog::load(handbook_dir() + "/tools.json");
  const Document ref_doc = load_document(ref_path);
  ToolCall ref;
  try {
    ref = ToolCall::from_json(ref_doc.value, "the reference");
  } catch (const Error& e) {
    fail(Location{ref_path}, e.bare_message(), "REF must be {\"name\": ..., \"arguments\": {...}}");
  }
  const auto problems = cat.validate(ref);
  if (!problems.empty()) fail(Location{ref_path}, "the reference call is invalid: " + problems.front().message);
  const std::string pred = pred_path == "-" ? std::string(std::istreambuf_iterator<char>(std::cin), {}) : read_file(pred_path);
  const DenseArgumentReward reward(cat);
  nlohmann::json out = reward.score_text(ref, pred).to_json();
  std::cout << out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
}

void register_reward(CLI::App& app) {
  auto* r = app.add_subcommand("reward", "The dense argument reward of the paper (eq. 1-4)");
  r->require_subcommand(1);
  auto* s = r->add_subcommand("score", "Score raw model text against a reference call; prints one JSON object");
  static std::string ref, pred;
  s->add_option("--ref", ref, "Reference call JSON file: {\"name\", \"arguments\"}")->required();
  s->add_option("--pred", pred, "Raw model response text file ('-' for stdin)")->required();
  s->callback([] { score(ref, pred); });
}

}  // namespace russ::app
