// russ tools subcommands.
#include "app/commands.h"

namespace russ::app {

void register_tools(CLI::App& app) { (void)app; }

}  // namespace russ::app
