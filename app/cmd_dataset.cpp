// russ dataset build|stats — the SFT trace dataset from the expert (and optionally a teacher LLM).
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/config.h"
#include "datasets/builder.h"
#include "guidelines/handbook.h"

namespace russ::app {

static void build(const std::string& config, const std::string& out) {
  const DatasetConfig cfg = load_config<DatasetConfig>(config);
  const Handbook hb = Handbook::load(handbook_dir());
  const DatasetReport rep = build_dataset(hb, cfg, out);
  const auto& m = rep.manifest;
  std::printf("dataset %s: %zu episodes (expert success %.3f), %zu train + %zu val records, template %s\n", out.c_str(), rep.episodes,
              m["expert_success_rate"].get<double>(), rep.train_records, rep.val_records, m["template"].get<std::string>().c_str());
  size_t possible = 0, covered = 0;
  for (const auto& [id, g] : m["per_guideline"].items()) {
    possible += g["branches_possible"].get<size_t>();
    covered += g["branches_covered"].get<size_t>();
  }
  std::printf("branch coverage %zu/%zu, tools missing: %s, leakage: %s\n", covered, possible, m["tools_missing"].dump().c_str(),
              m["leakage"]["ok"].get<bool>() ? "none" : "LEAK");
  if (!m["teacher"].is_null()) std::printf("teacher: %s\n", m["teacher"].dump().c_str());
}

void register_dataset(CLI::App& app) {
  auto* d = app.add_subcommand("dataset", "Build and inspect the SFT trace dataset");
  d->require_subcommand(1);
  auto* b = d->add_subcommand("build", "Run the expert over the training guidelines and write the trace dataset");
  static std::string config = "configs/dataset.json", out;
  b->add_option("--config", config, "Dataset config JSON")->check(CLI::ExistingFile);
  b->add_option("--out", out, "Output directory")->required();
  b->callback([] { build(config, out); });
  auto* s = d->add_subcommand("stats", "Examples, episodes, lengths, tool / branch / source distributions of a dataset");
  static std::string dir;
  s->add_option("DIR", dir, "Dataset directory")->required();
  s->callback([] { std::cout << dataset_stats(dir).dump(2) << "\n"; });
}

}  // namespace russ::app
