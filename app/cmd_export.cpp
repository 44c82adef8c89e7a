// russ export — a run directory → a self-contained deployment bundle (runtime/bundle.h); russ bundle verify.
#include <iostream>

#include "app/commands.h"
#include "common/error.h"
#include "runtime/bundle.h"

namespace russ::app {

void register_export(CLI::App& app) {
  auto* e = app.add_subcommand("export", "Write a deployment bundle (merged model, adapters, handbook, template, eval, SHA-256 manifest) from a run");
  static rt::ExportOptions opt;
  e->add_option("--run", opt.run_dir, "Run directory: the pipeline's RUN (ppo/ or sft/) or a plain SFT run (model/ + adapter/)")->required();
  e->add_option("--out", opt.out_dir, "Bundle directory to write")->required();
  e->add_option("--eval", opt.eval_dirs, "Extra eval directories with eval.json (RUN/eval/* are included by themselves)");
  e->add_flag("--force", opt.overwrite, "Replace an existing bundle directory");
  e->callback([] {
    opt.handbook_dir = handbook_dir();
    const nlohmann::json m = rt::export_bundle(opt);
    std::cout << "wrote " << opt.out_dir << ": " << m["files"].size() << " files, model from " << m["model"]["stage"].get<std::string>()
              << ", template " << m["chat_template"]["version"].get<std::string>() << ", " << m["eval"].size() << " eval summaries\n";
    const nlohmann::json& me = m["model"]["eval"];
    if (me.value("status", "") != "present") std::cout << "note: " << me.value("note", std::string("no evaluation of the exported model")) << "\n";
    if (m.contains("run_state") && !m["run_state"]["evals_missing"].empty())
      std::cout << "note: the run has not finished " << m["run_state"]["evals_missing"].dump() << " (recorded in manifest.json)\n";
  });

  auto* b = app.add_subcommand("bundle", "Inspect deployment bundles");
  b->require_subcommand(1);
  auto* v = b->add_subcommand("verify", "Check every file of a bundle against its manifest (exit 1 on any mismatch)");
  static std::string dir;
  v->add_option("BUNDLE", dir, "Bundle directory")->required();
  v->callback([] {
    const rt::Bundle bundle = rt::open_bundle(dir);
    std::cout << "ok: " << bundle.manifest["files"].size() << " files match the manifest (" << bundle.template_version << ")\n";
  });
}

}  // namespace russ::app
