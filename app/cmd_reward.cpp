// russ reward subcommands.
#include "app/commands.h"

namespace russ::app {

void register_reward(CLI::App& app) { (void)app; }

}  // namespace russ::app
