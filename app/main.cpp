// russ: the command-line entry point. Parses the command line, dispatches to a subcommand group and turns
// russ::Error into "russ: error: ..." with exit code 1 (usage errors exit 2 through CLI11).
#include <cstdio>
#include <cstdlib>
#include <exception>

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "common/error.h"

namespace russ::app {

GlobalOptions& global_options() {
  static GlobalOptions g;
  return g;
}

std::string handbook_dir() {
  if (!global_options().handbook.empty()) return global_options().handbook;
  if (const char* env = std::getenv("RUSS_HANDBOOK"); env && *env) return env;
  return RUSS_DEFAULT_HANDBOOK;
}

}  // namespace russ::app

int main(int argc, char** argv) {
  CLI::App app{"russ — guideline-driven robotic ultrasound agent: handbook, tools, reward, training, evaluation"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  app.add_option("--handbook", russ::app::global_options().handbook,
                 "Handbook directory (tools.json, train/, heldout/); default $RUSS_HANDBOOK or the built-in one");

  russ::app::register_guidelines(app);
  russ::app::register_tools(app);
  russ::app::register_reward(app);
  russ::app::register_sim(app);
  russ::app::register_demo(app);
  russ::app::register_dataset(app);
  russ::app::register_export(app);
#ifdef RUSS_WITH_MODEL
  russ::app::configure_runtime();
  russ::app::register_tokenizer(app);
  russ::app::register_model(app);
#endif
#ifdef RUSS_WITH_TRAINER
  russ::app::register_train(app);
  russ::app::register_eval(app);
#endif
#ifdef RUSS_WITH_PIPELINE
  russ::app::register_pipeline(app);
#endif
#ifdef RUSS_WITH_DEPLOY
  russ::app::register_run(app);
  russ::app::register_serve(app);
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const russ::Error& e) {
    std::fprintf(stderr, "russ: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "russ: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
