// russ pipeline [report] — thin front end over pipeline/pipeline.h: the whole method in one command.
#include <cstdio>

#include "app/commands.h"
#include "common/config.h"
#include "pipeline/pipeline.h"

namespace russ::app {

void register_pipeline(CLI::App& app) {
  auto* p = app.add_subcommand("pipeline", "dataset → base → SFT → PPO → eval (base, SFT, SFT+PPO, expert) → report; resumes after a kill");
  static std::string config = "configs/default.json";
  static PipelineOptions opt;
  static bool dump = false;
  p->add_option("--config", config, "Pipeline config JSON (configs/default.json, configs/quick.json)")->check(CLI::ExistingFile);
  p->add_option("--out", opt.out, "Run directory (default: the config's out)");
  p->add_flag("--dump-config", dump, "Print the resolved config and exit");
  p->callback([] {
    const PipelineConfig cfg = load_config<PipelineConfig>(config);
    if (dump) {
      std::printf("%s\n", to_json(cfg).dump(2).c_str());
      return;
    }
    opt.handbook_dir = handbook_dir();
    opt.config_file = config;
    run_pipeline(cfg, opt);
  });
  auto* r = p->add_subcommand("report", "Rewrite RUN_DIR/report.md (Table 1 with our rows, stage times, plots)");
  static std::string run_dir;
  r->add_option("RUN_DIR", run_dir, "Pipeline run directory")->required()->check(CLI::ExistingDirectory);
  r->callback([] { std::printf("%s\n", write_pipeline_report(run_dir).c_str()); });
}

}  // namespace russ::app
