// Registration functions of the russ subcommand groups; each lives in its own cmd_*.cpp and stays thin.
#pragma once

#include <CLI/CLI.hpp>

namespace russ::app {

// Options shared by every subcommand (handbook location, ...), filled before the callbacks run.
struct GlobalOptions {
  std::string handbook;  // directory with tools.json, train/ and heldout/; "" = RUSS_HANDBOOK or built-in default
};
GlobalOptions& global_options();
// The handbook directory to use: --handbook, else $RUSS_HANDBOOK, else the source tree's guidelines/handbook.
std::string handbook_dir();

void register_guidelines(CLI::App& app);
void register_tools(CLI::App& app);
void register_reward(CLI::App& app);
void register_sim(CLI::App& app);
void register_demo(CLI::App& app);
void register_dataset(CLI::App& app);
// Deployment bundles (app/cmd_export.cpp, torch-free); run and serve a bundle (cmd_run.cpp, cmd_serve.cpp: RUSS_WITH_DEPLOY).
void register_export(CLI::App& app);
void register_run(CLI::App& app);
void register_serve(CLI::App& app);

// Model front ends (app/cmd_model.cpp), built when libtorch is (RUSS_WITH_MODEL).
void register_tokenizer(CLI::App& app);
void register_model(CLI::App& app);
// Threads and allocator settings of model/runtime.h; called once at start-up.
void configure_runtime();
// Training (app/cmd_train.cpp) and evaluation of a model policy (app/cmd_eval.cpp), built with the trainer.
void register_train(CLI::App& app);
void register_eval(CLI::App& app);
// The one-command pipeline (app/cmd_pipeline.cpp), built with russ_pipeline (RUSS_WITH_PIPELINE).
void register_pipeline(CLI::App& app);

}  // namespace russ::app
